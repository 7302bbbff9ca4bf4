; symbarrier SMT-LIB2 export (dreal dialect)
; model: smt2_linear_tanh (tests/data/smt2_linear_tanh.yaml)
; model sha256: fd4df2827e03c28e304ecf47da54fa47ca2d7e7dd8e5bb2cd8c689e7516ca750
; certificate: hand-chosen W and level (test fixture)
; W(x) = 0.3*x1^2 + 0.7*x1*x2 + x2^2
; level l = 0.6
; query initial: W - l < 0 on X0
; asserted: the negation, x in the region and goal(x) >= 0
; expected: unsat
(set-logic QF_NRA)
(declare-fun x1 () Real)
(declare-fun x2 () Real)
(assert (<= (- (/ 1 2)) x1))
(assert (<= x1 (/ 1 2)))
(assert (<= (- (/ 1 2)) x2))
(assert (<= x2 (/ 1 2)))
(assert
 (let (
  (goal (- (+ (+ (* (/ 5404319552844595 9007199254740992 2) (* x1 x1)) (* (* (/ 3152519739159347 4503599627370496) x1) x2)) (* x2 x2)) (/ 5404319552844595 9007199254740992)))
 )
 (and
  (and (<= (- (/ 1 2)) x1) (<= x1 (/ 1 2)) (<= (- (/ 1 2)) x2) (<= x2 (/ 1 2)))
  (>= goal 0)
 )))
(check-sat)
(exit)
