# Case 1 of section 4.3 over six layouts.  Every layout keeps every sentence of the
# paper's description: 15 x 15 cells, c(x, y, 0) = 0.2 everywhere, no obstacles; the
# robots of Table 3 (a1 at (10,8), r_p 6, eta 0.1; a2 at (10,6), r_p 4, eta 0.3); v1
# (health 10) and v2 (health 50).  v1 is the worse and the closer victim for both
# robots and both reach it at step 3: 3 moves from each, inside both perception fields
# and at least half a cell inside their rims (distance at most 3.5 from a2, the text
# leaves v1 six cells); v2 is one a1 sees at the start ("both robots prioritise v1 over
# v2": a1 knows v2), 5 moves from a1 (a1 can detect it at step 5) and at least half a
# cell inside a1's rim, outside a2's field, and more than a1's radius from v1 (it
# "remains outside of their perception fields" once the robots are at v1).  The whole
# grid is uncertain (S(0) = 20 %), so the paper's +17.2 % is within reach.
# The victims walk (p_s = 0.6), 20 seeds per layout; the claims are judged with the
# layout as the unit (six layouts, the least a paired test needs).  Three supervisors:
# the saropt profile's exact `paths`; the paper profile with its pattern search
# restarted until the budget is spent; and the exact supervisor with the paper's
# horizon, the longest local path (`supervisor.horizon: local`), which borrows the
# selfish runs (they do not call a supervisor).
#
#   saropt study studies/cases/layouts/case1_layouts.yaml --jobs 2 --resume
name: case1-layouts
description: "Section 4.3, case 1 over six layouts that fit the paper's description, three supervisors, 20 seeds"
base: ../scenarios/case1.yaml
scenarios:
  # L1: v1 west, v2 east (the single-run layout)
  - name: case1-L1
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [6, 6], health: 10}, {position: [14, 9], health: 50}]}}
  - name: case1-L1-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [6, 6], health: 10}, {position: [14, 9], health: 50}]}}
  - name: case1-L1-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [6, 6], health: 10}, {position: [14, 9], health: 50}]}}
    controllers: [cooperative]
    borrow: case1-L1
  # L2: mirrored: v1 east, v2 west
  - name: case1-L2
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [12, 6], health: 10}, {position: [4, 9], health: 50}]}}
  - name: case1-L2-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [12, 6], health: 10}, {position: [4, 9], health: 50}]}}
  - name: case1-L2-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [12, 6], health: 10}, {position: [4, 9], health: 50}]}}
    controllers: [cooperative]
    borrow: case1-L2
  # L3: v1 on a2's row, v2 on a1's row, east
  - name: case1-L3
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [6, 5], health: 10}, {position: [14, 7], health: 50}]}}
  - name: case1-L3-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [6, 5], health: 10}, {position: [14, 7], health: 50}]}}
  - name: case1-L3-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [6, 5], health: 10}, {position: [14, 7], health: 50}]}}
    controllers: [cooperative]
    borrow: case1-L3
  # L4: v1 south-east, v2 on a1's row, west
  - name: case1-L4
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [12, 4], health: 10}, {position: [4, 7], health: 50}]}}
  - name: case1-L4-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [12, 4], health: 10}, {position: [4, 7], health: 50}]}}
  - name: case1-L4-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [12, 4], health: 10}, {position: [4, 7], health: 50}]}}
    controllers: [cooperative]
    borrow: case1-L4
  # L5: v1 south-west, v2 north of a1
  - name: case1-L5
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [6, 4], health: 10}, {position: [10, 12], health: 50}]}}
  - name: case1-L5-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [6, 4], health: 10}, {position: [10, 12], health: 50}]}}
  - name: case1-L5-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [6, 4], health: 10}, {position: [10, 12], health: 50}]}}
    controllers: [cooperative]
    borrow: case1-L5
  # L6: v1 east on a2's row, v2 north of a1
  - name: case1-L6
    overrides: {victims: {stay_probability: 0.6, placed: [{position: [12, 5], health: 10}, {position: [8, 12], health: 50}]}}
  - name: case1-L6-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, victims: {stay_probability: 0.6, placed: [{position: [12, 5], health: 10}, {position: [8, 12], health: 50}]}}
  - name: case1-L6-horizon-local
    overrides: {supervisor: {horizon: local}, victims: {stay_probability: 0.6, placed: [{position: [12, 5], health: 10}, {position: [8, 12], health: 50}]}}
    controllers: [cooperative]
    borrow: case1-L6
seeds: {start: 1, count: 20}
steps: 9
controllers: [selfish, cooperative]
