// Invalid DTMC whose probabilities depend on a variable: at s=0 command 1 sums to 0.5+0.25.
// PRISM 4.10 (prism vardep.pm -pf 'P=? [ F s=2 ]'): Error: Probabilities in command 1 of
// module "m" sum to less than one (e.g. 0.75) for some states ... (line 7, column 3).
dtmc
module m
  s : [0..2] init 0;
  [] s<2 -> (s+1)/4 : (s'=s+1) + 0.5 : (s'=0);
  [] s=2 -> true;
endmodule
