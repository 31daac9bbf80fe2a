# Case 5 of section 4.3: "Combined scenario".
#
# Fixed by the paper:
#   - 6 victims, a set of obstacles, 35 time steps; the grid is "30 x 15";
#   - seven sub-areas with c(x, y, 0): E'1 0.7, E'2 0.4, E'3..E'6 0.2, E'7 0.1;
#     0.5 everywhere else;
#   - robots of Table 3, case 5: a1 (9,17) r_p 7 eta 0.1, a2 (5,15) r_p 3 eta 0.3;
#   - Table 6 (final health, visits, detection step) and the story: selfish -- both
#     robots visit v3, then go to the south-west quadrant and each visits v2; 4 victims
#     undetected, 1 deceased (v4).  Cooperative -- a1 visits v4 and a2 v3, then they
#     explore different sub-areas and also detect v2, v5, v6; 1 undetected (v1), none
#     deceased.  Cooperative final certainty +27.6 %.
#   - Initial health, reconstructed from Table 6 (the paper freezes a victim's health
#     when it is detected; its "health state" is the health at detection, or at the
#     end): with alpha 0.25, beta 1/60, gamma 1, h_crit 30, a victim with h0 = 30 has
#     29.75 after one step and 60 - 30.25 (61/60)^(k-1) after k: 24.9 at k = 10 (v2,
#     selfish), 17.2 at 22 (v2, cooperative), 21.87 at 15 (v5), 11.15 at 30 (v6) and
#     6.94 at 35 (v1, and v5, v6 undetected by selfish): so v1, v2, v5, v6 start at 30.
#     With h0 < 30, 60 - (60 - h0)(61/60)^k gives 17.97 at k = 3 and 14.34 at 8 for
#     h0 = 20 (v3), 6.03 at 11 and 0 before 35 for h0 = 15 (v4).
# Chosen here:
#   - grid width 15 (x) and height 30 (y): Table 3's a1 (9,17) only fits if its second
#     coordinate runs to 30, so the robots are the literal 0-based [8, 16] and [4, 14];
#     "south-west" is small x and small y;
#   - positions of victims, sub-areas and obstacles (drawn below, y up): v3 [4, 11]
#     in both initial fields (a2 at distance 3.0, a1 at 6.4); v2 [2, 4] in E'7, 7 moves
#     beyond v3; v4 [13, 12] (health 15) in a1's initial field but in a pocket behind
#     the wall x = 11 whose shortest way from a1 is 10 moves; v5 [12, 6] below it;
#     v6 [3, 27] and v1 [12, 28] in the north, outside every initial field;
#   - tau_int 18 instead of 30, as in case 3 (a2's r_p 3 field has only 29 cells);
#   - static victims (stay_probability 1.0), as in case 1.
# Note: the health freezes at detection (victims.health_freezes_on_detection, the
# default), so the health at the end of a detected victim is its health at
# detection, as in Table 6; an undetected v3 (h0 20) dies near step 25 and an
# undetected v4 (h0 15) near step 18.
#
#    y 29 ...............      legend: A a1, B a2, 1..6 victims v1..v6, # obstacle
#      28 ............1..      sub-areas (x0,y0)-(x1,y1): E'1 (3,13)-(9,18) 0.7,
#      27 ...6...........      E'2 (0,8)-(3,12) 0.4, E'3 (12,3)-(14,15) 0.2,
#      26 .......####....      E'4 (7,0)-(11,5) 0.2, E'5 (0,24)-(6,29) 0.2,
#      ..                      E'6 (9,24)-(14,29) 0.2, E'7 (0,0)-(5,6) 0.1
#      22 ..#............
#      18 ..#............
#      16 ........A..####
#      14 ....B......#...
#      12 ...........#.4.
#      11 ....3......#...
#      10 ...........#...
#       6 ......####..5..
#       4 ..2............
#       0 ...............
name: case5
grid: {width: 15, height: 30}
obstacles:
  rectangles:
    - [11, 10, 11, 16]
    - [12, 16, 14, 16]
    - [6, 6, 9, 6]
    - [2, 18, 2, 22]
    - [7, 26, 10, 26]
initial_certainty:
  default: 0.5
  regions:
    - {rectangle: [3, 13, 9, 18], value: 0.7}    # E'1
    - {rectangle: [0, 8, 3, 12], value: 0.4}     # E'2
    - {rectangle: [12, 3, 14, 15], value: 0.2}   # E'3
    - {rectangle: [7, 0, 11, 5], value: 0.2}     # E'4
    - {rectangle: [0, 24, 6, 29], value: 0.2}    # E'5
    - {rectangle: [9, 24, 14, 29], value: 0.2}   # E'6
    - {rectangle: [0, 0, 5, 6], value: 0.1}      # E'7
victims:
  stay_probability: 1.0
  placed:
    - {position: [12, 28], health: 30}   # v1
    - {position: [2, 4], health: 30}     # v2
    - {position: [4, 11], health: 20}    # v3
    - {position: [13, 12], health: 15}   # v4
    - {position: [12, 6], health: 30}    # v5
    - {position: [3, 27], health: 30}    # v6
robots:
  - {start: [8, 16], perception_radius: 7, eta: 0.1}   # a1, Table 3 (9,17)
  - {start: [4, 14], perception_radius: 3, eta: 0.3}   # a2, Table 3 (5,15)
supervisor: {tau_int: 18}
