; symbarrier SMT-LIB2 export (dreal dialect)
; model: smt2_poly_balls (tests/data/smt2_poly_balls.yaml)
; model sha256: 9eba0d0e069fc359e68322551f8281bce795f3074a14ba335ff10157e402868e
; certificate: hand-chosen W and level (test fixture)
; W(x) = x1^2 + x2^2
; level l = 1.0
; query lie: grad W . f + gamma < 0 on domain \ (X0 U U)
; asserted: the negation, x in the region and goal(x) >= 0
; expected: unsat
(set-logic QF_NRA)
(declare-fun x1 () Real)
(declare-fun x2 () Real)
(assert (<= (- (/ 5 2)) x1))
(assert (<= x1 (/ 5 2)))
(assert (<= (- (/ 5 2)) x2))
(assert (<= x2 (/ 5 2)))
(assert
 (let (
  (goal (+ (- (* (* 2 x1) (- x2 x1)) (* (* 2 x2) (+ (+ x1 x2) (* x2 (* x2 x2))))) (/ 4722366482869645 9007199254740992 524288)))
  (t20 (- x1 (/ 3 2)))
  (t22 (- x2 (/ 3 2)))
 )
 (and
  (not (<= (- (+ (* x1 x1) (* x2 x2)) (/ 1 4)) 0))
  (not (<= (- (+ (* t20 t20) (* t22 t22)) (/ 1 4)) 0))
  (>= goal 0)
 )))
(check-sat)
(exit)
