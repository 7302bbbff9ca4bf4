symbarrier-template: 1
description: all degree-2 monomials (the paper's template)
kind: polynomial
degree: 2
min_degree: 2
