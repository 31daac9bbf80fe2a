# Case 2 of section 4.3 over six layouts.  Every layout keeps every sentence of the
# paper's description: 15 x 15 cells, known (c = 1) except the sub-area E' (c = 0); the
# robots of Table 3 (a1 at (6,10), r_p 6, eta 0.1; a2 at (6,8), r_p 4, eta 0.3); one
# victim v1 that both selfish robots reach at step 4 (4 moves from each) and that is
# farther from a1 than from a2; every cell of E' farther from both robots than v1 (more
# than 4 moves).  These leave v1 only two cells, (10,8) and (2,8) in the paper's 1-based
# coordinates, both at exactly a2's perception radius 4 (on the rim: a cell 4 moves away
# is at least 4 cells away); E' takes the places the last condition leaves (the eastern
# band, the southern band, blocks of them).  With "closer" counted in moves at least 81
# cells are certain at the start, so the totals can differ at most 2.8-fold (the paper:
# "almost 4 times"); the certainty gained is judged too.  The victim walks (p_s = 0.6),
# 20 seeds per layout; the claims are judged with the layout as the unit.
# Two supervisors: the saropt profile's exact `paths`, and the paper profile with its
# pattern search restarted until the budget is spent.
#
#   saropt study studies/cases/layouts/case2_layouts.yaml --jobs 2 --resume
name: case2-layouts
description: "Section 4.3, case 2 over six layouts that fit the paper's description, two supervisors, 20 seeds"
base: ../scenarios/case2.yaml
scenarios:
  # L1: v1 east of the robots, E' the eastern band beyond it
  - name: case2-L1
    overrides: {initial_certainty: {default: 1.0, regions: [{rectangle: [10, 0, 14, 14], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [9, 7], health: 25}]}}
  - name: case2-L1-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 1.0, regions: [{rectangle: [10, 0, 14, 14], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [9, 7], health: 25}]}}
  # L2: v1 east, E' the southern band
  - name: case2-L2
    overrides: {initial_certainty: {default: 1.0, regions: [{rectangle: [0, 0, 14, 2], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [9, 7], health: 25}]}}
  - name: case2-L2-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 1.0, regions: [{rectangle: [0, 0, 14, 2], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [9, 7], health: 25}]}}
  # L3: v1 west, E' the eastern band on the other side
  - name: case2-L3
    overrides: {initial_certainty: {default: 1.0, regions: [{rectangle: [10, 0, 14, 14], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [1, 7], health: 25}]}}
  - name: case2-L3-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 1.0, regions: [{rectangle: [10, 0, 14, 14], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [1, 7], health: 25}]}}
  # L4: v1 west, E' the southern band
  - name: case2-L4
    overrides: {initial_certainty: {default: 1.0, regions: [{rectangle: [0, 0, 14, 2], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [1, 7], health: 25}]}}
  - name: case2-L4-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 1.0, regions: [{rectangle: [0, 0, 14, 2], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [1, 7], health: 25}]}}
  # L5: v1 east, E' a north-eastern block
  - name: case2-L5
    overrides: {initial_certainty: {default: 1.0, regions: [{rectangle: [10, 8, 14, 14], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [9, 7], health: 25}]}}
  - name: case2-L5-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 1.0, regions: [{rectangle: [10, 8, 14, 14], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [9, 7], health: 25}]}}
  # L6: v1 west, E' a south-eastern block
  - name: case2-L6
    overrides: {initial_certainty: {default: 1.0, regions: [{rectangle: [10, 0, 14, 6], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [1, 7], health: 25}]}}
  - name: case2-L6-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, initial_certainty: {default: 1.0, regions: [{rectangle: [10, 0, 14, 6], value: 0.0}]}, victims: {stay_probability: 0.6, placed: [{position: [1, 7], health: 25}]}}
seeds: {start: 1, count: 20}
steps: 9
controllers: [selfish, cooperative]
