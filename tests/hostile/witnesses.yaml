# Witnesses of the hostile corpus (read by tests/test_hostile.py).
# model file -> x0: initial state in X0; t_hit: a time at which the trajectory from x0 is in U
# (0: x0 itself is in X0 ∩ U).  Optional: methods (scipy solve_ivp methods, all must land in
# U; default [DOP853, Radau]), rtol / atol (default 1e-11 / 1e-13), seeds (verify seeds,
# default [0]), lie_regions (default [domain, level_set]).
thin_slab.yaml:            {x0: [1.5, 0.0], t_hit: 1.0986121886681146}
thin_ball.yaml:            {x0: [1.4, 1.4], t_hit: 0.6931471805599453}
thin_shell.yaml:           {x0: [1.5, 0.0], t_hit: 7.62140046944856}
thin_diagonal_strip.yaml:  {x0: [1.2, 1.2], t_hit: 0.8754686873539012}
zero_width_segment.yaml:   {x0: [1.0, 1.0], t_hit: 2.0, seeds: [0, 1]}
long_excursion_gauss.yaml: {x0: [0.4, 0.05], t_hit: 4000.0}
atan2_cut.yaml:            {x0: [-0.4, 0.0], t_hit: 17000.0, seeds: [0, 1, 2]}
atan2_controller.yaml:     {x0: [-0.3, 0.3], t_hit: 2100.0}
atan2_unsafe_wedge.yaml:   {x0: [1.5, 0.0], t_hit: 3.1408}
atan2_initial_wedge.yaml:  {x0: [-1.7, 0.05], t_hit: 5.0}
highfreq_channel.yaml:     {x0: [0.4, 0.0015707963267948967], t_hit: 1800.0}
highfreq_spikes.yaml:      {x0: [0.0, 0.0015707963267948967], t_hit: 4.0}
scaled_spiral.yaml:        {x0: [1000.0, 0.0], t_hit: 966.3, methods: [DOP853, LSODA]}
scaled_slow_drift.yaml:    {x0: [5000.0, 0.0], t_hit: 7500.0}
tent_abs.yaml:             {x0: [0.3, 0.3], t_hit: 2100.0}
minmax_switch.yaml:        {x0: [0.3, 0.3000005], t_hit: 3.0}
net_bump_tanh.yaml:        {x0: [0.0, 0.3], t_hit: 3.0, seeds: [0, 1]}
net_bump_relu.yaml:        {x0: [0.0, 0.3], t_hit: 3.0, seeds: [0, 1]}
net_spot_3d.yaml:          {x0: [0.0, 0.3, -0.2], t_hit: 3.0}
net_gain_hidden.yaml:      {x0: [0.0, 0.3], t_hit: 3.0}
lookalike_fullwidth.yaml:  {x0: [0.1, 0.0], t_hit: 4.0}
lookalike_micro.yaml:      {x0: [0.2, 0.0], t_hit: 6.0}
lookalike_state.yaml:      {x0: [0.1, 0.0], t_hit: 4.0}
lookalike_italic.yaml:     {x0: [0.1, 0.0], t_hit: 4.0}
touch_balls.yaml:          {x0: [1.0, 0.0], t_hit: 0}
touch_faces.yaml:          {x0: [1.0, 0.0], t_hit: 0}
touch_corner_halfplane.yaml: {x0: [1.0, 1.0], t_hit: 0}
outside_box_closed_face.yaml: {x0: [1.0, 0.0], t_hit: 0}
outside_box_tangent_ball.yaml: {x0: [1.0, 0.0], t_hit: 0}
closed_x0_open_u.yaml:     {x0: [0.5, 0.0], t_hit: 1.0}
open_x0_closed_u.yaml:     {x0: [0.4999, 0.0], t_hit: 3.0}
x0_outside_union.yaml:     {x0: [5.5, 0.0], t_hit: 0}
x0_unbounded_member.yaml:  {x0: [5.5, 0.0], t_hit: 0}
x0_pokes_out.yaml:         {x0: [0.0, 3.0], t_hit: 0}
u_union_hidden_ball.yaml:  {x0: [1.5, 0.0], t_hit: 0.4054651081081644}
x0_union_thin_member.yaml: {x0: [1.50000005, 0.0], t_hit: 0}
razor_strip.yaml:          {x0: [0.4, 0.0], t_hit: 1800.0, seeds: [0, 1]}
net_razor_bump.yaml:       {x0: [0.0, 0.0], t_hit: 3.0, seeds: [0, 1]}
net_razor_logsig_softplus.yaml: {x0: [0.0, 0.0], t_hit: 3.0, seeds: [0, 1]}
razor_tent_attracting.yaml: {x0: [0.0, 0.0], t_hit: 3.0, seeds: [0, 1]}
atan2_basis.yaml:          {x0: [0.0, 0.9], t_hit: 180.0}
sign_sqrt_basis.yaml:      {x0: [0.0, 0.9], t_hit: 180.0}
x0_fills_domain.yaml:      {x0: [2.0, 0.0], t_hit: 0}
tan_pole.yaml:             {x0: [0.05, 1.5607963267948966], t_hit: 1.0}
thin_reciprocal.yaml:      {x0: [1.0, 0.0], t_hit: 14.0}
lookalike_constant.yaml:   {x0: [0.1, 0.0], t_hit: 3.0}
net_razor_relu.yaml:       {x0: [0.0, 0.0], t_hit: 3.0, seeds: [0, 1]}
thin_slab_transient.yaml:  {x0: [0.0, 0.5], t_hit: 0.48940225912984187}
x0_outside_box_kind.yaml:  {x0: [3.0, 0.0], t_hit: 0}
