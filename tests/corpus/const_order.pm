// The model type after a constant, and a constant used before the line that defines it;
// PRISM accepts both.
const int N = 3;
const double slot = 2*sigma;
dtmc
const double sigma = 0.125;

module m
  x : [0..N] init 0;
  [] x<N -> slot : (x'=x+1) + 1-slot : (x'=x);
  [] x=N -> true;
endmodule

rewards "time"
  x<N : 1;
endrewards
