# Case 3 of section 4.3 over six layouts.  Every layout keeps every sentence of the
# paper's description: 15 x 15 cells, c(x, y, 0) = 0.5 everywhere, a set of obstacles
# (they block movement, not sight); the robots of Table 3 (a1 at (9,10), r_p 7, eta
# 0.1; a2 at (5,8), r_p 3, eta 0.3); v1 (health 20) and v2 (health 15, the more
# critical).  a1's field holds both victims, a2's only v1 (all at least half a cell
# inside the rims); a1 reaches v1 in 2 moves, a2 in 5 (round a wall), a1 reaches v2 in
# 10 (round a pocket's wall) -- the paper's detection steps; v2 is more than a1's radius
# from v1 (once at v1 the robots lose it).  v1 stays at [6, 8]: with a1 2 moves from
# it and within 2.5 cells of a2 the text leaves two cells, [6, 7] and [6, 8], and no
# straight wall at x = 5 makes a2's way to [6, 7] 5 moves; the layouts vary v2, its
# pocket and a2's wall.
# The whole grid is half certain (S(0) = 50 %), so the paper's +18.7 % is within reach.
# tau_int 18 as in the single-run case (a2's r_p 3 field has 29 cells).
# The victims walk (p_s = 0.6), 20 seeds per layout; the claims are judged with the
# layout as the unit (six layouts, the least a paired test needs).  Three supervisors
# as in case1_layouts.yaml (exact `paths`, the paper profile's pattern search
# restarted, the exact one with `horizon: local`).
#
#   saropt study studies/cases/layouts/case3_layouts.yaml --jobs 2 --resume
name: case3-layouts
description: "Section 4.3, case 3 over six layouts that fit the paper's description, three supervisors, 20 seeds"
base: ../scenarios/case3.yaml
scenarios:
  # L1: v2 east in a pocket open to the south (the single-run layout)
  - name: case3-L1
    overrides: {obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
  - name: case3-L1-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
  - name: case3-L1-horizon-local
    overrides: {supervisor: {horizon: local}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
    controllers: [cooperative]
    borrow: case3-L1
  # L2: v2 north in a pocket open to the east
  - name: case3-L2
    overrides: {obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[5, 12, 13, 12], [5, 13, 5, 14]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [10, 14], health: 15}]}}
  - name: case3-L2-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[5, 12, 13, 12], [5, 13, 5, 14]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [10, 14], health: 15}]}}
  - name: case3-L2-horizon-local
    overrides: {supervisor: {horizon: local}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[5, 12, 13, 12], [5, 13, 5, 14]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [10, 14], health: 15}]}}
    controllers: [cooperative]
    borrow: case3-L2
  # L3: v2 east in a pocket open to the north
  - name: case3-L3
    overrides: {obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 3, 12, 12], [13, 3, 14, 3]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
  - name: case3-L3-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 3, 12, 12], [13, 3, 14, 3]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
  - name: case3-L3-horizon-local
    overrides: {supervisor: {horizon: local}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 3, 12, 12], [13, 3, 14, 3]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
    controllers: [cooperative]
    borrow: case3-L3
  # L4: v2 south-east in a pocket open to the south
  - name: case3-L4
    overrides: {obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[11, 3, 11, 9], [12, 9, 14, 9]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [13, 5], health: 15}]}}
  - name: case3-L4-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[11, 3, 11, 9], [12, 9, 14, 9]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [13, 5], health: 15}]}}
  - name: case3-L4-horizon-local
    overrides: {supervisor: {horizon: local}, obstacles: {cells: [[5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[11, 3, 11, 9], [12, 9, 14, 9]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [13, 5], health: 15}]}}
    controllers: [cooperative]
    borrow: case3-L4
  # L5: a2's wall longer (a2 goes round its northern end only)
  - name: case3-L5
    overrides: {obstacles: {cells: [[5, 4], [5, 5], [5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
  - name: case3-L5-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, obstacles: {cells: [[5, 4], [5, 5], [5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
  - name: case3-L5-horizon-local
    overrides: {supervisor: {horizon: local}, obstacles: {cells: [[5, 4], [5, 5], [5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[12, 4, 12, 11], [13, 11, 14, 11]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [14, 7], health: 15}]}}
    controllers: [cooperative]
    borrow: case3-L5
  # L6: v2 north in a pocket open to the east, a2's wall longer
  - name: case3-L6
    overrides: {obstacles: {cells: [[5, 4], [5, 5], [5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[5, 12, 13, 12], [5, 13, 5, 14]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [10, 14], health: 15}]}}
  - name: case3-L6-paper-restarts
    overrides: {profile: paper, supervisor: {solver_options: {restarts: true}}, obstacles: {cells: [[5, 4], [5, 5], [5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[5, 12, 13, 12], [5, 13, 5, 14]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [10, 14], health: 15}]}}
  - name: case3-L6-horizon-local
    overrides: {supervisor: {horizon: local}, obstacles: {cells: [[5, 4], [5, 5], [5, 6], [5, 7], [5, 8], [5, 9]], rectangles: [[5, 12, 13, 12], [5, 13, 5, 14]]}, victims: {stay_probability: 0.6, placed: [{position: [6, 8], health: 20}, {position: [10, 14], health: 15}]}}
    controllers: [cooperative]
    borrow: case3-L6
seeds: {start: 1, count: 20}
steps: 10
controllers: [selfish, cooperative]
