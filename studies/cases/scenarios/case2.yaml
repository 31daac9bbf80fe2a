# Case 2 of section 4.3: "Conflict in victim detection and area coverage".
#
# Fixed by the paper:
#   - 15 x 15 grid, 1 victim, 9 time steps;
#   - the area is known, c = 1, except a sub-area E' that is completely unknown, c = 0;
#   - robots of Table 3, case 2: a1 (6,10) r_p 6 eta 0.1, a2 (6,8) r_p 4 eta 0.3,
#     i.e. 0-based [5, 9] and [5, 7];
#   - the story: selfish -- both robots go to v1, visit it at step 4, then follow
#     identical paths to the closest cells of E'.  Cooperative -- a1, farther from the
#     victim, goes straight to E'; a2 visits v1 at step 4.  Cooperative final scan
#     certainty "almost 4 times" the selfish one.
# Chosen here:
#   - v1 at [9, 7]: 4 moves from both robots (so both can visit it at step 4), at
#     distance 4.00 from a2 (on the edge of its field: r <= r_p counts as perceived)
#     and 4.47 from a1 (farther, as the text says);
#   - E' = [10, 10] .. [14, 14] (a 5 x 5 corner): its nearest cell is 5.10 from a1
#     (inside a1's field), 3.16 from v1 and outside a2's initial field, so the victim
#     is closer to the robots than E' and E' is the next target after the victim;
#   - v1's health 25 (the text gives none; critical, so the local controllers want it);
#   - static victims (stay_probability 1.0), as in case 1 and for the same reasons;
#   - tau_int 30 (Table 1).
# Note: with 200 of 225 cells already certain, the *total* certainty cannot grow 4-fold;
# the report gives the ratio of S(T) and the ratio of the certainty gained.
name: case2
grid: {width: 15, height: 15}
initial_certainty:
  default: 1.0
  regions: [{rectangle: [10, 10, 14, 14], value: 0.0}]   # E'
victims:
  stay_probability: 1.0
  placed:
    - {position: [9, 7], health: 25}     # v1
robots:
  - {start: [5, 9], perception_radius: 6, eta: 0.1}   # a1, Table 3 (6,10)
  - {start: [5, 7], perception_radius: 4, eta: 0.3}   # a2, Table 3 (6,8)
