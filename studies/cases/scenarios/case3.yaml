# Case 3 of section 4.3: "Exploitation of perception fields".
#
# Fixed by the paper:
#   - 15 x 15 grid, c(x, y, 0) = 0.5 everywhere, a set of obstacles (they block
#     movement, not sight); 2 victims, health 20 (v1) and 15 (v2); 10 time steps;
#   - robots of Table 3, case 3: a1 (9,10) r_p 7 eta 0.1, a2 (5,8) r_p 3 eta 0.3,
#     i.e. 0-based [8, 9] and [4, 7];
#   - a1's field holds both victims, a2's only v1;
#   - the story: selfish -- both robots visit v1, a1 at step 2 and a2 at step 5
#     (v1 is reached faster, so its path grades higher than v2's even though v2 is
#     more critical); v2 is never found.  Cooperative -- a2 finds v1 at step 5 and a1
#     finds v2 at step 10.  Cooperative final certainty +18.7 %.
# Chosen here:
#   - v1 at [6, 8]: 2 moves from a1; distance 2.24 from a2 but behind a wall
#     (obstacles [5, 6]..[5, 9]) that makes a2's shortest way 5 moves;
#   - v2 at [14, 7]: distance 6.32 from a1 (in its field), 10 from a2 (never in its
#     field on the way to v1), 8.06 from v1 (out of a1's field once a1 is at v1); a
#     wall x = 12, y = 4..11 with a cap [13..14, 11] makes a1's shortest way 10 moves;
#   - tau_int 18 instead of Table 1's 30: a2's field (r_p 3) has only 29 cells, so two
#     fields can never share more than 30 and no conflict would ever be registered.
#     18 keeps Table 1's ratio to the smaller field (30 of the 49 cells of r_p 4);
#   - static victims (stay_probability 1.0), as in case 1.
name: case3
grid: {width: 15, height: 15}
obstacles:
  cells: [[5, 6], [5, 7], [5, 8], [5, 9]]
  rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]
initial_certainty: {default: 0.5}
victims:
  stay_probability: 1.0
  placed:
    - {position: [6, 8], health: 20}     # v1
    - {position: [14, 7], health: 15}    # v2
robots:
  - {start: [8, 9], perception_radius: 7, eta: 0.1}   # a1, Table 3 (9,10)
  - {start: [4, 7], perception_radius: 3, eta: 0.3}   # a2, Table 3 (5,8)
supervisor: {tau_int: 18}
