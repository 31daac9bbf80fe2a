# The CSV tables of a study's report (saropt.studies.aggregate computes them), one file
# each, in this order.  A table given as a mapping has one row per (scenario, label) group
# after the columns scenario and label: each column is "<statistic> <column>" over the
# group's runs, the column one of results.csv or first_step / first_health (the first
# detection of each victim over the runs).  Statistics: mean (of the finite values), var,
# std (sample, ddof 1, of the finite values), min, max (of all values), median, lo, hi
# (of all values, NaN for none), nanmax, mean_all (the mean where every run has a value,
# else empty), count, reached (finite values), runs (no column), rise (the step at which
# the mean certainty curve reaches the level named).  Keys with @ repeat, together, for
# each rise level.  A table given as a list is computed by code; these are its columns.
certainty_over_time: [scenario, label, step, runs, mean, std, min, max]
rise_times:
  runs: runs
  final_certainty_mean: mean final_certainty_percent
  final_certainty_std: std final_certainty_percent
  r@_mean: mean r@
  r@_reached: reached r@
  r@_of_mean_curve: rise @
victims:
  runs: runs
  victims_total: mean victims_total
  found_mean: mean victims_found
  found_var: var victims_found
  found_min: min victims_found
  found_max: max victims_found
  found_alive_mean: mean victims_found_alive
  found_dead_mean: mean victims_found_dead
  deceased_mean: mean victims_deceased
  deceased_var: var victims_deceased
  deceased_min: min victims_deceased
  deceased_max: max victims_deceased
  deceased_before_found_mean: mean victims_deceased_before_found
  deceased_before_found_var: var victims_deceased_before_found
detections: [scenario, label, controller, solver, seed, victim, robot, step, health, first]
detection_summary:
  runs: runs
  victims_detected: count first_step
  step_mean: mean first_step
  step_median: median first_step
  step_max: hi first_step
  health_mean: mean first_health
  health_median: median first_health
  health_min: lo first_health
decision_time:
  runs: runs
  mean_decision_time_s: mean mean_decision_time_s
  std_decision_time_s: std mean_decision_time_s
  max_decision_time_s: nanmax mean_decision_time_s
  mean_decision_cpu_s: mean_all mean_decision_cpu_s
  supervisor_calls_mean: mean supervisor_calls
  wall_time_s_mean: mean wall_time_s
conflicts:
  runs: runs
  conflict_steps_mean: mean conflict_steps
  conflict_steps_var: var conflict_steps
  conflict_steps_min: min conflict_steps
  conflict_steps_max: max conflict_steps
  supervisor_calls_mean: mean supervisor_calls
supervisor: [scenario, label, calls, failures, failure_rate, solve_time_mean_s,
             solve_time_median_s, solve_time_max_s, gap_mean, gain_over_warm_mean, statuses]
