// Invalid for PRISM although the bad state is unreachable: command 1 sums to 1.4 at x=3, and
// PRISM's default engine checks every state of the variables' ranges where the guard holds.
// PRISM 4.10 (prism unreachable_sum.pm -pf 'P=? [ F x=1 ]'): Error: Probabilities in command 1
// of module "m" sum to more than one (e.g. 1.4) for some states ... (line 8, column 3).
dtmc
module m
  x : [0..3] init 0;
  [] true -> (x=3 ? 0.9 : 0.5) : (x'=min(x+1, 1)) + 0.5 : (x'=0);
endmodule
