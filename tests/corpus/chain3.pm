// 3-state DTMC with closed forms (hand-derived; q = 1-p):
//   s=0 --p--> s=1 --p--> s=2 (goal, absorbing); every failure (prob. q) goes back to s=0.
// Expected steps to the goal, E0 and E1 (reward 1 per step in s<2):
//   E0 = 1 + p*E1 + q*E0,  E1 = 1 + q*E0   =>  p^2 * E0 = 1 + p  =>  E0 = (1+p)/p^2,  E1 = 1 + q*E0.
//   p=1/2: E0 = 6, E1 = 4;   p=1/5: E0 = 30;   p=1: E0 = 2;   p=1/3: E0 = 12.
// P(F<=2 goal) = p^2 (the only 2-step path 0->1->2); P(F<=3 goal) = p^2 + q*p^2 = p^2*(2-p) (adds 0->0->1->2).
// P(s<2 at step 2) = 1 - p^2, so R{"steps"}[I=2] = 1 - p^2; R{"steps"}[C<=2] = 2 (the goal needs >= 2 steps).
dtmc

const double p;           // undefined: probability of a step forward

module chain
  s : [0..2] init 0;
  [go] s=0 -> p : (s'=1) + (1-p) : (s'=0);
  [go] s=1 -> p : (s'=2) + (1-p) : (s'=0);
  [] s=2 -> true;
endmodule

label "goal" = s=2;

rewards "steps"
  s<2 : 1;
endrewards

rewards "moves"            // action reward: 2 per 'go' step, so R{"moves"}[F goal] = 2*E0
  [go] true : 2;
endrewards
