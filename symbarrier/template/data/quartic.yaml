symbarrier-template: 1
description: all monomials of degree 2 to 4
kind: polynomial
degree: 4
min_degree: 2
