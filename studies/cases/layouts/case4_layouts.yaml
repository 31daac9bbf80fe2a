# Case 4 of section 4.3 over six layouts.  Every layout keeps every sentence of the
# paper's description: 15 x 15 cells; two sub-areas, E'1 with c(x, y, 0) = 0 and E'2
# with 0.3, everything else 0.9; the robots of Table 3 (a1 at (8,7), r_p 4, eta 0.1; a2
# at (8,9), r_p 4, eta 0.3); a1 closer to E'1 than a2 (E'1 on a1's side); E'1 inside
# both robots' perception fields at the start (its nearest row 1 cell from a1 and 3
# from a2, not on a rim), E'2 outside both (at least 5 cells from a2), so that the
# selfish robots both see only E'1 and the supervisor's global map is what can send
# a2 to E'2.  The unknown areas are large (the initial total certainty is 46-64 %), so
# the paper's +29.8 % is within reach (S(T) is capped by the 225 cells).
# No victims: nothing random happens, one seed per layout; the claims are judged with
# the layout as the unit (six layouts, the least a paired test needs).
# Two supervisors: the saropt profile's exact `paths`, and the paper profile with its
# pattern search restarted until the budget is spent (instead of the general case's
# no-restart setting, which does not improve on the warm start in the cases).
#
#   saropt study studies/cases/layouts/case4_layouts.yaml --jobs 2 --resume
name: case4-layouts
description: "Section 4.3, case 4 over six layouts that fit the paper's description, two supervisors"
base: ../scenarios/case4.yaml
scenarios:
  # L1: E'1 the six southern rows, E'2 the two northern rows
  - name: case4-L1
    overrides: {initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [0, 13, 14, 14], value: 0.3}]}}
  - name: case4-L1-paper-restarts
    overrides:
      profile: paper
      initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [0, 13, 14, 14], value: 0.3}]}
      supervisor: {solver_options: {restarts: true}}
  # L2: E'1 narrower (x 2..12)
  - name: case4-L2
    overrides: {initial_certainty: {default: 0.9, regions: [{rectangle: [2, 0, 12, 5], value: 0.0}, {rectangle: [0, 13, 14, 14], value: 0.3}]}}
  - name: case4-L2-paper-restarts
    overrides:
      profile: paper
      initial_certainty: {default: 0.9, regions: [{rectangle: [2, 0, 12, 5], value: 0.0}, {rectangle: [0, 13, 14, 14], value: 0.3}]}
      supervisor: {solver_options: {restarts: true}}
  # L3: E'2 an eastern block, 5 columns from a2
  - name: case4-L3
    overrides: {initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [12, 7, 14, 14], value: 0.3}]}}
  - name: case4-L3-paper-restarts
    overrides:
      profile: paper
      initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [12, 7, 14, 14], value: 0.3}]}
      supervisor: {solver_options: {restarts: true}}
  # L4: E'2 a western block, 5 columns from a2
  - name: case4-L4
    overrides: {initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [0, 7, 2, 14], value: 0.3}]}}
  - name: case4-L4-paper-restarts
    overrides:
      profile: paper
      initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [0, 7, 2, 14], value: 0.3}]}
      supervisor: {solver_options: {restarts: true}}
  # L5: E'1 a central block south of a1
  - name: case4-L5
    overrides: {initial_certainty: {default: 0.9, regions: [{rectangle: [3, 1, 11, 5], value: 0.0}, {rectangle: [0, 13, 14, 14], value: 0.3}]}}
  - name: case4-L5-paper-restarts
    overrides:
      profile: paper
      initial_certainty: {default: 0.9, regions: [{rectangle: [3, 1, 11, 5], value: 0.0}, {rectangle: [0, 13, 14, 14], value: 0.3}]}
      supervisor: {solver_options: {restarts: true}}
  # L6: E'2 the north-eastern part of the northern rows
  - name: case4-L6
    overrides: {initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [8, 13, 14, 14], value: 0.3}]}}
  - name: case4-L6-paper-restarts
    overrides:
      profile: paper
      initial_certainty: {default: 0.9, regions: [{rectangle: [0, 0, 14, 5], value: 0.0}, {rectangle: [8, 13, 14, 14], value: 0.3}]}
      supervisor: {solver_options: {restarts: true}}
seeds: [1]
steps: 10
controllers: [selfish, cooperative]
