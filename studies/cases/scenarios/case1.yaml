# Case 1 of section 4.3: "Conflict in victim detection".
#
# Fixed by the paper:
#   - 15 x 15 grid, c(x, y, 0) = 0.2 everywhere, no obstacles mentioned;
#   - 2 victims with health 10 (v1) and 50 (v2); 9 time steps;
#   - robots of Table 3, case 1: a1 (10,8) r_p 6 eta 0.1, a2 (10,6) r_p 4 eta 0.3,
#     i.e. 0-based [9, 7] and [9, 5];
#   - the story: with the selfish controller both robots target v1 (worse health and
#     closer) and detect it at step 3; v2 stays outside their perception fields
#     afterwards.  With the cooperative controller a2 detects v1 at step 3 and a1 is
#     redirected to v2, detected at step 5.  Cooperative final certainty +17.2 %.
# Chosen here (the figure is lost):
#   - v1 at [6, 6]: 3 moves (Chebyshev distance) from both robots, inside both fields
#     (distance 3.16 from each), so both can detect it at step 3;
#   - v2 at [14, 9]: 5 moves from a1 and inside a1's initial field (distance 5.39 <= 6),
#     outside a2's (6.40 > 4), and 8.5 cells from v1 (outside a1's field once a1 is
#     at v1) -- so a1 is the cheaper robot to redirect and can reach v2 at step 5;
#   - victims do not move (stay_probability 1.0 instead of the paper's p_s = 0.6): the
#     text ties every detection step to a distance, as for static victims; with one
#     seed a random walk would make the story a matter of luck.  Everything else of
#     the model (health dynamics, Table 1) is kept;
#   - tau_int 30 (Table 1): the robots start 2 cells apart, their fields share more.
name: case1
grid: {width: 15, height: 15}
initial_certainty: {default: 0.2}
victims:
  stay_probability: 1.0
  placed:
    - {position: [6, 6], health: 10}     # v1
    - {position: [14, 9], health: 50}    # v2
robots:
  - {start: [9, 7], perception_radius: 6, eta: 0.1}   # a1, Table 3 (10,8)
  - {start: [9, 5], perception_radius: 4, eta: 0.3}   # a2, Table 3 (10,6)
