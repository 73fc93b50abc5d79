// A DTMC whose state x=1 is a deadlock (PRISM fixes it with a self-loop and keeps its
// rewards; Storm 2.0.0's builder gives it state reward 0). Values: PRISM 4.10 (the RESULT
// lines); by hand: P(x=1 after k steps) = 1-2^-k, so R{"s"}[I=5] = 1 + 2*31/32 = 47/16.
dtmc
module m
  x : [0..1] init 0;
  [] x=0 -> 0.5:(x'=1) + 0.5:(x'=0);
endmodule
rewards "r"
  true : 1;
endrewards
rewards "s"
  x=1 : 2;
  true : 1;
endrewards
