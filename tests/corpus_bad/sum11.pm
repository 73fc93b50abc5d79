// Invalid DTMC: the probabilities of command 3 of module "die" sum to 1.1. PRISM 4.10 says
// (prism sum11.pm -pf 'P=? [ F s=3 ]'):
//   Error: Probabilities in command 3 of module "die" sum to more than one (e.g. 1.1) for some
//   states. Perhaps the guard needs to be strengthened (line 10, column 3).
dtmc
module die
  s : [0..3] init 0;
  [] s=0 -> 0.5 : (s'=1) + 0.5 : (s'=2);
  [] s=1 -> 0.5 : (s'=3) + 0.5 : (s'=0);
  [] s=2 -> 0.6 : (s'=3) + 0.5 : (s'=0);
  [] s=3 -> true;
endmodule
