# Case 4 of section 4.3: "Exploitation of sensor accuracies".
#
# Fixed by the paper:
#   - 15 x 15 grid, no victims mentioned, 10 time steps;
#   - two sub-areas: E'1 with c(x, y, 0) = 0 and E'2 with 0.3; everywhere else 0.9;
#   - robots of Table 3, case 4: a1 (8,7) r_p 4 eta 0.1 (the accurate sensor),
#     a2 (8,9) r_p 4 eta 0.3, i.e. 0-based [7, 6] and [7, 8];
#   - the story: selfish -- both robots go to E'1 (largest gain in certainty).
#     Cooperative -- a1, closer to E'1 and more accurate, goes to E'1, a2 to E'2.
#     Cooperative final certainty +29.8 %.
# Chosen here:
#   - E'1 = [2, 0] .. [12, 4] (below the robots): 2 rows from a1, 4 from a2, so both
#     see unknown cells of it at the start;
#   - E'2 = [2, 13] .. [12, 14] (above): 5 rows from a2, outside both initial fields,
#     so a local controller only finds it by chance, the supervisor (global map) can
#     plan for it;
#   - no victims; tau_int 30 (Table 1: the r_p 4 fields 2 cells apart share 40 cells).
name: case4
grid: {width: 15, height: 15}
initial_certainty:
  default: 0.9
  regions:
    - {rectangle: [2, 0, 12, 4], value: 0.0}     # E'1
    - {rectangle: [2, 13, 12, 14], value: 0.3}   # E'2
robots:
  - {start: [7, 6], perception_radius: 4, eta: 0.1}   # a1, Table 3 (8,7)
  - {start: [7, 8], perception_radius: 4, eta: 0.3}   # a2, Table 3 (8,9)
