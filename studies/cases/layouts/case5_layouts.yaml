# Case 5 of section 4.3 over six layouts.  Every layout keeps every sentence of the
# paper's description: the "30 x 15" grid (15 wide, 30 high, as the single-run file
# explains), a set of obstacles (those of scenarios/case5.yaml), seven sub-areas with
# c(x, y, 0) 0.7, 0.4, 0.2, 0.2, 0.2, 0.2, 0.1 (E'1..E'7, disjoint) and 0.5 elsewhere;
# the robots of Table 3 (a1 at (9,17), r_p 7, eta 0.1; a2 at (5,15), r_p 3, eta 0.3);
# six victims with the initial health reconstructed from Table 6 (30, 30, 20, 15, 30,
# 30).  What the story needs of the geometry: v3 inside both initial perception fields
# (both selfish robots visit it first), half a cell off the rims; v4 inside a1's field
# only, behind the wall x = 11 so that a1's way to it (at most 11 moves: Table 6 has it
# detected at step 11) is longer than the straight one; v2 in the south-west quadrant
# (where the selfish robots go next); v1 and v6 outside both initial fields (v1 stays
# undetected, v6 is found at step 30).  The single-run layout had v3 exactly on a2's
# rim (3 cells away); here it is at most 2.5 cells from a2.  tau_int 18 as in the
# single-run case.  The victims walk (p_s = 0.6), 20 seeds per layout; the claims are
# judged with the layout as the unit (six layouts, the least a paired test needs).
# Three supervisors as in case1_layouts.yaml (exact `paths`, the paper profile's
# pattern search restarted, the exact one with `horizon: local`).
#
#   saropt study studies/cases/layouts/case5_layouts.yaml --jobs 2 --resume
name: case5-layouts
description: "Section 4.3, case 5 over six layouts that fit the paper's description, three supervisors, 20 seeds"
base: ../scenarios/case5.yaml
scenarios:
  # L1: the single-run layout with v3 off a2's rim (2 cells from a2)
  - name: case5-L1
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L1-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L1-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
    controllers: [cooperative]
    borrow: case5-L1
  # L2: v2 and v5 farther south, v3 south-east of a2
  - name: case5-L2
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [3, 2], health: 30}, {position: [5, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 4], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L2-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [3, 2], health: 30}, {position: [5, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 4], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L2-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [3, 2], health: 30}, {position: [5, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 4], health: 30}, {position: [3, 27], health: 30}]}}
    controllers: [cooperative]
    borrow: case5-L2
  # L3: v3 in E'1 next to a2, v1 and v6 moved in the north
  - name: case5-L3
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [13, 27], health: 30}, {position: [2, 4], health: 30}, {position: [3, 13], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [1, 25], health: 30}]}}
  - name: case5-L3-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [13, 27], health: 30}, {position: [2, 4], health: 30}, {position: [3, 13], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [1, 25], health: 30}]}}
  - name: case5-L3-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [13, 27], health: 30}, {position: [2, 4], health: 30}, {position: [3, 13], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [1, 25], health: 30}]}}
    controllers: [cooperative]
    borrow: case5-L3
  # L4: v3 between the robots, v4 higher in its pocket (11 moves from a1)
  - name: case5-L4
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [1, 5], health: 30}, {position: [6, 13], health: 20}, {position: [13, 13], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L4-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [1, 5], health: 30}, {position: [6, 13], health: 20}, {position: [13, 13], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L4-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [1, 5], health: 30}, {position: [6, 13], health: 20}, {position: [13, 13], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
    controllers: [cooperative]
    borrow: case5-L4
  # L5: v4 at the pocket's western wall, v5 east, v1 and v6 nearer the middle
  - name: case5-L5
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [10, 27], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [12, 11], health: 15}, {position: [13, 7], health: 30}, {position: [5, 28], health: 30}]}}
  - name: case5-L5-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [10, 27], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [12, 11], health: 15}, {position: [13, 7], health: 30}, {position: [5, 28], health: 30}]}}
  - name: case5-L5-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [10, 27], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [12, 11], health: 15}, {position: [13, 7], health: 30}, {position: [5, 28], health: 30}]}}
    controllers: [cooperative]
    borrow: case5-L5
  # L6: L1's victims, the sub-areas moved and resized
  - name: case5-L6
    overrides: {initial_certainty: {default: 0.5, regions: [{rectangle: [3, 13, 9, 18], value: 0.7}, {rectangle: [0, 7, 3, 11], value: 0.4}, {rectangle: [12, 0, 14, 14], value: 0.2}, {rectangle: [6, 0, 10, 4], value: 0.2}, {rectangle: [0, 23, 6, 29], value: 0.2}, {rectangle: [8, 23, 14, 29], value: 0.2}, {rectangle: [0, 0, 4, 5], value: 0.1}]}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L6-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 0.5, regions: [{rectangle: [3, 13, 9, 18], value: 0.7}, {rectangle: [0, 7, 3, 11], value: 0.4}, {rectangle: [12, 0, 14, 14], value: 0.2}, {rectangle: [6, 0, 10, 4], value: 0.2}, {rectangle: [0, 23, 6, 29], value: 0.2}, {rectangle: [8, 23, 14, 29], value: 0.2}, {rectangle: [0, 0, 4, 5], value: 0.1}]}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
  - name: case5-L6-horizon-local
    overrides: {supervisor: {horizon: local}, initial_certainty: {default: 0.5, regions: [{rectangle: [3, 13, 9, 18], value: 0.7}, {rectangle: [0, 7, 3, 11], value: 0.4}, {rectangle: [12, 0, 14, 14], value: 0.2}, {rectangle: [6, 0, 10, 4], value: 0.2}, {rectangle: [0, 23, 6, 29], value: 0.2}, {rectangle: [8, 23, 14, 29], value: 0.2}, {rectangle: [0, 0, 4, 5], value: 0.1}]}, victims: {stay_probability: 0.6, placed: [{position: [12, 28], health: 30}, {position: [2, 4], health: 30}, {position: [4, 12], health: 20}, {position: [13, 12], health: 15}, {position: [12, 6], health: 30}, {position: [3, 27], health: 30}]}}
    controllers: [cooperative]
    borrow: case5-L6
seeds: {start: 1, count: 20}
steps: 35
controllers: [selfish, cooperative]
