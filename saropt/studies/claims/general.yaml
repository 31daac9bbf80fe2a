# The paper's claims about the general case (section 4.2), as data.
# Each claim: key, section, quote (the paper's words), parts (the first is the main part).
# A part compares `metric` of controller `a` with controller (or constant) `b`:
#   expect: ">" | "<" (a above / below b) | "~" (comparable within `margin`, tested by TOST)
#   kind:   mean (default; per-seed differences) | log_ratio (per-seed ratios) | variance
#   paper:  the paper's effect, as {a: .., b: ..} (its two numbers), {relative: r} (a is
#           (1 + r) times b's measured mean), {ratio: q} (for log_ratio) or {diff: d};
#           none: the paper states a direction only
#   margin: the margin of "comparable" or of "about": a number (the metric's units),
#           {relative: r} (r times b's measured mean) or {ratio: q} (a factor, log_ratio)
#   needs:  freeze (only with the health frozen at detection)
# Metrics: final (final total scan certainty [%]), r50 r70 r80 r85 r90 (steps to the level,
# T + 1 if never), found, deceased, conflicts (steps with a conflict), decision_time
# (CPU s per step where recorded), detection_step, detection_health (means over the
# run's first detections), rank (mean rank over final, found, deceased; 1 best).
source: "section 4.2, general case"
steps: 300
claims:
  - key: cov_above_80
    section: "4.2, Fig. 5"
    quote: "the selfish and cooperative controllers achieve a comparable total scan certainty of above 80 %"
    parts:
      - {metric: final, a: cooperative, b: 80, expect: ">"}
      - {metric: final, a: selfish, b: 80, expect: ">"}
  - key: cov_coop_selfish
    section: "4.2, Fig. 5"
    quote: "with a slightly higher percentage (around 85 %) for the cooperative controller"
    parts:
      - {metric: final, a: cooperative, b: selfish, expect: ">"}
  - key: rise80
    section: "4.2, Table 4"
    quote: "the cooperative controller is significantly faster in reaching particular levels of scan certainty in later stages (e.g., needs 14.4 % less time to reach an 80 % total scan certainty)"
    note: "Table 4: 208 vs 238 steps; 30/208 = 14.4 % is how much more time selfish needs, 30/238 = 12.6 % less time for cooperative"
    parts:
      - {metric: r80, a: cooperative, b: selfish, expect: "<", paper: {a: 208, b: 238}}
  - key: cov_acs
    section: "4.2, Fig. 5"
    quote: "The ACS controller reaches an overall scan certainty that is 6.71 % larger than that of the cooperative controller"
    note: "read as a relative increase: the paper's effect is 6.71 % of cooperative's measured mean"
    parts:
      - {metric: final, a: acs, b: cooperative, expect: ">", paper: {relative: 0.0671}}
  - key: rise_acs_early
    section: "4.2, Table 4"
    quote: "with a comparable rise time in earlier stages of simulation"
    note: "Table 4: 97 vs 97 steps to 50 %, 159 vs 157 to 70 %; margin 5 % of the paper's steps"
    parts:
      - {metric: r50, a: acs, b: cooperative, expect: "~", margin: 4.85}
      - {metric: r70, a: acs, b: cooperative, expect: "~", margin: 7.85}
  - key: cov_pure
    section: "4.2, Fig. 5"
    quote: "the pure MPC controller performs much better than the exhaustive controllers, but worse than the cooperative, selfish, and ACS controllers"
    parts:
      - {metric: final, a: pure_mpc, b: cooperative, expect: "<"}
      - {metric: final, a: pure_mpc, b: selfish, expect: "<"}
      - {metric: final, a: pure_mpc, b: acs, expect: "<"}
      - {metric: final, a: pure_mpc, b: exhaustive, expect: ">"}
  - key: cov_exh_worst
    section: "4.2, Fig. 5"
    quote: "the exhaustive controller shows the worst performance regarding the area coverage"
    parts:
      - {metric: final, a: exhaustive, b: cooperative, expect: "<"}
      - {metric: final, a: exhaustive, b: selfish, expect: "<"}
      - {metric: final, a: exhaustive, b: acs, expect: "<"}
      - {metric: final, a: exhaustive, b: pure_mpc, expect: "<"}
  - key: found_equal
    section: "4.2, Fig. 6(a)"
    quote: "the cooperative and selfish controllers achieve a similar number of 25 victims found"
    note: "margin 1 victim"
    parts:
      - {metric: found, a: cooperative, b: selfish, expect: "~", margin: 1}
  - key: found_top
    section: "4.2, Fig. 6(a)"
    quote: "Both the selfish and cooperative controllers outperform the pure MPC, ACS, and exhaustive controllers in terms of victim detection"
    parts:
      - {metric: found, a: cooperative, b: pure_mpc, expect: ">"}
      - {metric: found, a: cooperative, b: acs, expect: ">"}
      - {metric: found, a: cooperative, b: exhaustive, expect: ">"}
      - {metric: found, a: selfish, b: pure_mpc, expect: ">"}
      - {metric: found, a: selfish, b: acs, expect: ">"}
      - {metric: found, a: selfish, b: exhaustive, expect: ">"}
  - key: dead_top
    section: "4.2, Fig. 6(b)"
    quote: "using these controllers correspond to the least number of victims deceased"
    parts:
      - {metric: deceased, a: cooperative, b: pure_mpc, expect: "<", needs: freeze}
      - {metric: deceased, a: cooperative, b: acs, expect: "<", needs: freeze}
      - {metric: deceased, a: cooperative, b: exhaustive, expect: "<", needs: freeze}
      - {metric: deceased, a: selfish, b: pure_mpc, expect: "<", needs: freeze}
      - {metric: deceased, a: selfish, b: acs, expect: "<", needs: freeze}
      - {metric: deceased, a: selfish, b: exhaustive, expect: "<", needs: freeze}
  - key: variance
    section: "4.2, Fig. 6"
    quote: "the cooperative controller has lower variances, i.e., 0.134 and 0.345, for respectively the number of victims found and deceased than those (i.e., 3.10 and 2.22) of the selfish controller"
    parts:
      - {metric: found, a: cooperative, b: selfish, expect: "<", kind: variance, paper: {a: 0.134, b: 3.10}}
      - {metric: deceased, a: cooperative, b: selfish, expect: "<", kind: variance, paper: {a: 0.345, b: 2.22}, needs: freeze}
  - key: found_acs_exh
    section: "4.2, Fig. 6(a)"
    quote: "the ACS controller detects more victims than the exhaustive one"
    parts:
      - {metric: found, a: acs, b: exhaustive, expect: ">"}
  - key: pure_victims
    section: "4.2, Fig. 6"
    quote: "the pure MPC method outperforms both the ACS and exhaustive controllers, compared to the cooperative and selfish controllers less victims are detected and more victims are deceased"
    parts:
      - {metric: found, a: pure_mpc, b: cooperative, expect: "<"}
      - {metric: found, a: pure_mpc, b: selfish, expect: "<"}
      - {metric: deceased, a: pure_mpc, b: cooperative, expect: ">", needs: freeze}
      - {metric: deceased, a: pure_mpc, b: selfish, expect: ">", needs: freeze}
      - {metric: found, a: pure_mpc, b: acs, expect: ">"}
      - {metric: found, a: pure_mpc, b: exhaustive, expect: ">"}
  - key: detection_equal
    section: "4.2, Fig. 6(c, d)"
    quote: "the cooperative and selfish controllers perform equally well considering the detection time and health state of victims"
    note: "margin 10 % of selfish's mean"
    parts:
      - {metric: detection_step, a: cooperative, b: selfish, expect: "~", margin: {relative: 0.1}}
      - {metric: detection_health, a: cooperative, b: selfish, expect: "~", margin: {relative: 0.1}}
  - key: detection_pure
    section: "4.2, Fig. 6(c, d)"
    quote: "the detection time and health state of the victims found is at a comparable level (i.e., it is slightly worse) as those of the cooperative and selfish controllers"
    note: "margin 10 % of the other controller's mean"
    parts:
      - {metric: detection_step, a: pure_mpc, b: cooperative, expect: "~", margin: {relative: 0.1}}
      - {metric: detection_health, a: pure_mpc, b: cooperative, expect: "~", margin: {relative: 0.1}}
      - {metric: detection_step, a: pure_mpc, b: selfish, expect: "~", margin: {relative: 0.1}}
      - {metric: detection_health, a: pure_mpc, b: selfish, expect: "~", margin: {relative: 0.1}}
  - key: time_pure
    section: "4.2, Table 5"
    quote: "the computation time per decision for the cooperative controller (i.e., 4.5 s) is almost half of the computation time when only MPC is used"
    note: "Table 5: 4.5 s vs 8.6 s, ratio 0.52; 'about' read as within a factor 1.25; only ratios compare across machines"
    parts:
      - {metric: decision_time, a: cooperative, b: pure_mpc, expect: "<", kind: log_ratio, paper: {ratio: 0.523}, margin: {ratio: 1.25}}
  - key: time_selfish
    section: "4.2, Table 5"
    quote: "compared to the average decision making time of the selfish controller (i.e., 3.5 s)"
    note: "Table 5 gives selfish 3.2 s (ratio 1.41), the text 3.5 s (ratio 1.29); the paper's effect is Table 5's"
    parts:
      - {metric: decision_time, a: cooperative, b: selfish, expect: ">", kind: log_ratio, paper: {ratio: 1.406}, margin: {ratio: 1.1}}
  - key: time_fast
    section: "4.2, Table 5"
    quote: "ACS and exhaustive: about 0 s per decision"
    parts:
      - {metric: decision_time, a: acs, b: selfish, expect: "<", kind: log_ratio}
      - {metric: decision_time, a: exhaustive, b: selfish, expect: "<", kind: log_ratio}
  - key: conflicts
    section: "4.2, Fig. 7"
    quote: "compared to the selfish controller search conflicts happen less when the cooperative controller is used"
    parts:
      - {metric: conflicts, a: cooperative, b: selfish, expect: "<"}
  - key: ranking
    section: "4.2, end"
    quote: "the cooperative controller significantly outperforms the other methods. The next best controller is the selfish controller"
    note: "per seed, the mean of the ranks on final certainty, victims found and deceased (1 best)"
    parts:
      - {metric: rank, a: cooperative, b: selfish, expect: "<"}
      - {metric: rank, a: cooperative, b: pure_mpc, expect: "<"}
      - {metric: rank, a: cooperative, b: acs, expect: "<"}
      - {metric: rank, a: cooperative, b: exhaustive, expect: "<"}
      - {metric: rank, a: selfish, b: pure_mpc, expect: "<"}
      - {metric: rank, a: selfish, b: acs, expect: "<"}
      - {metric: rank, a: selfish, b: exhaustive, expect: "<"}
  - key: robustness
    section: "4.2, end"
    quote: "while the performance degrades after the supervisory MPC controller is excluded from the control architecture, the performance of the SaR robotic team is still better than the other control methods"
    note: "the paper argues from the selfish controller (the supervisor excluded throughout), which the claims above cover; here the cooperative controller runs with each supervisor call failing with probability 0.5 (the local paths then stay in force), on the same seeds as the intact runs"
    parts:
      - {metric: final, a: cooperative_faults, b: pure_mpc, expect: ">"}
      - {metric: final, a: cooperative_faults, b: acs, expect: ">"}
      - {metric: final, a: cooperative_faults, b: exhaustive, expect: ">"}
      - {metric: found, a: cooperative_faults, b: pure_mpc, expect: ">"}
      - {metric: found, a: cooperative_faults, b: acs, expect: ">"}
      - {metric: found, a: cooperative_faults, b: exhaustive, expect: ">"}
      - {metric: final, a: cooperative_faults, b: cooperative, expect: "<"}
# Table 4: steps to reach each level (null: not within 300). The rule: both within 2 steps
# -> comparable (margin 5 % of the cooperative controller's steps); else the paper's order,
# its effect the difference of its steps where both are given. One pre-declared family.
table4:
  section: "4.2, Table 4"
  levels: [50, 70, 80, 85, 90]
  steps:
    cooperative: [97, 157, 208, 291, null]
    selfish: [104, 167, 238, null, null]
    acs: [97, 159, 218, 249, 292]
    pure_mpc: [112, 229, null, null, null]
    exhaustive: [null, null, null, null, null]
table5:
  cooperative: 4.5
  selfish: 3.2
  acs: 0.0
  pure_mpc: 8.6
  exhaustive: 0.0
