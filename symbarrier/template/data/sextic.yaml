symbarrier-template: 1
description: all monomials of degree 2 to 6
kind: polynomial
degree: 6
min_degree: 2
