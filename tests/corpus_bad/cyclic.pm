// Constants defined in terms of each other. PRISM 4.10: Error: Cyclic dependency in
// definition of constant "a" ("b+1", line 5, column 15).
dtmc
const int b = a;
const int a = b+1;
module m
  x : [0..1] init 0;
  [] true -> true;
endmodule
