# Where the implementation departs from the paper's text: one entry per deviation, the
# single source of the Deviations section of every report and of the table in
# docs/deviations.md (python -m saropt.studies.deviations docs/deviations.md rewrites it).
# {max_evaluations} stands for the paper profile's pattern-search budget per call.
deviations:
- key: ev_scale
  topic: e_v membership functions
  paper: trapezoids of Fig. 4 (lost), read as spread evenly over [0, 1]
  saropt: 'on the compressed scale of (1 - eta) exp(-r): low up to 0.003, medium to 0.015, high above'
  paper_profile: linear over [0, 1] (low [0, 0, 0.2, 0.45], medium [0.2, 0.45, 0.55, 0.8], high [0.55,
    0.8, 1, 1])
  reason: (1 - eta) exp(-r) spans three decades over a perception field; on the linear scale every victim
    more than two cells away is 'low' and, by Table 2, ranks with an empty unexplored cell
  variant: ev-linear
- key: rho_scale
  topic: priority scale
  paper: not stated (Fig. 4 lost)
  saropt: rho on [0, 100]
  paper_profile: rho on [0, 100]
  reason: 'with rho on [0, 1] and c1 = 2, c2 = 5, lambda = 0.6 no path of three or more cells grades above
    its own first move (eq. (10)): the local planner degenerates to a greedy step'
  variant: rho-unit
- key: discount
  topic: exploration discount, eq. (8)
  paper: lambda**k with k the absolute time step
  saropt: lambda**(k - kappa), counted from the current step
  paper_profile: lambda**(k - kappa)
  reason: '0.6**k vanishes after a few dozen steps (0.6**300 = 1e-67): every path''s exploration degree
    would be 0 and every robot would stand still'
- key: normalise
  topic: normalisation of J, eq. (11)
  paper: 'Remark 2: the terms are normalised, not how'
  saropt: grade term divided by c2 * rho_max; certainty term = certainty the paths add, in cells
  paper_profile: the same
  reason: 'both terms then count cells and neither swamps the other with w1 = 1, w2 = 0.05; `supervisor.normalise:
    false` gives eq. (11) verbatim'
- key: planner
  topic: local planner
  paper: A* + Yen's k shortest paths to every cell (k not given)
  saropt: exact branch-and-bound over all simple paths in the perception field (best grade, never below
    Yen's)
  paper_profile: 'Yen''s k = 3 shortest simple paths to every cell (unit weights: A* adds nothing)'
  reason: the exact planner finds the path of highest grade; Yen's candidates are shortest paths and miss
    the detours that explore more
  variant: planner-yen
- key: obstacles
  topic: random obstacles
  paper: '''seeded random placement'', count not given'
  saropt: 100 random obstacle cells (10 %), placed so that every free cell stays reachable
  paper_profile: the same
  reason: a plausible density that keeps the 40 x 25 grid connected
  variant: obstacles-50
- key: backend
  topic: supervisor and pure-MPC solver
  paper: MATLAB pattern search, waypoints rounded to cells
  saropt: 'paths: the exact path-set formulation, which returns the certified optimum'
  paper_profile: pattern search with MATLAB's defaults (no restarts, mesh 1 to 1e-6, expansion 2, contraction
    0.5)
  reason: an optimum proven at every call leaves no solver effect in the results
  variant: supervisor-pattern
- key: budget
  topic: supervisor budget
  paper: '''a limited time budget'', not stated'
  saropt: the backend's default work-budget preset (deterministic)
  paper_profile: '{max_evaluations} pattern-search evaluations per call (deterministic), calibrated so
    that pure MPC decides in about 1.9 times the cooperative controller''s time, as Table 5 (8.6 s vs
    4.5 s)'
  reason: a wall-clock budget makes runs depend on the machine; a work budget does not
  variant: budget-small
- key: horizon
  topic: prediction horizon
  paper: N^p = the longest local path, max_i l(P_i)
  saropt: a fixed H moves per path, the largest perception radius (6 in the general case)
  paper_profile: the same
  reason: a fixed horizon gives the solvers a fixed program size; the local paths are cut or extended
    to it for the warm start; supervisor.horizon = local gives the paper's N^p (the case layout studies
    run it as the variants '-horizon-local')
  variant: horizon-4
- key: corner
  topic: corner cutting
  paper: 8 neighbours (Fig. 2a), corners not discussed
  saropt: a diagonal move between two obstacle cells is allowed (corner cutting)
  paper_profile: the same
  reason: the paper's movement model names no exception
- key: tau_int_cases
  topic: conflict threshold in cases 3 and 5
  paper: tau_int = 30 (Table 1)
  saropt: '18'
  paper_profile: '18'
  reason: 'a perception field of radius 3 has 29 cells: with 30 no conflict could ever be registered'
- key: freeze
  topic: health after detection
  paper: not stated in the text; Table 6 fits only a frozen health
  saropt: frozen at the first detection (victims.health_freezes_on_detection)
  paper_profile: the same
  reason: reconstructing case 5's initial health from Table 6 reproduces all nine values only if the health
    stops changing at detection
- key: eta
  topic: eta, eq. (3)
  paper: the prose calls eta = 1 perfect; eq. (3) gives sigma_i = eta_i at the robot's cell, so eta near
    0 is accurate
  saropt: eq. (3) as written
  paper_profile: the same
  reason: the case study (robot 1 with eta 0.1 is the accurate one) follows the equation
- key: receding
  topic: how long a supervisor plan holds
  paper: 'not stated: the supervisor ''is activated'' on a conflict'
  saropt: every controller decides every step; the robots make the first move of the supervisor's paths,
    the supervisor is called again at the next step while the conflict lasts, and the local controllers
    resume when it ends
  paper_profile: the same
  reason: a receding horizon, as the paper's MPC; the plan is not followed to its end
- key: case_budget
  topic: supervisor budget in the cases
  paper: not stated
  saropt: the default work-budget preset (the certified optimum)
  paper_profile: the general case's {max_evaluations} pattern-search evaluations per call, no restarts,
    unchanged in the cases
  reason: one budget for every scenario; calibrated on the general case, it seldom improves on the warm
    start in the small cases, so there cooperative is close to selfish
- key: cases
  topic: the structured cases
  paper: layouts only in the lost figures; victims move with p_s = 0.6
  saropt: layouts chosen to fit the text (studies/cases/scenarios); single-seed files keep the victims
    still, the *_seeds files use p_s = 0.6 over 20 seeds; tau_int 18 in cases 3 and 5
  paper_profile: the same
  reason: with one seed a random walk makes the story a matter of luck; a perception field of radius 3
    has 29 cells, so tau_int = 30 could never register a conflict
