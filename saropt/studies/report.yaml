# The texts and markdown tables of a study's report.md, as data (saropt.studies.markdown
# renders them).  A section is a list of blocks, each followed by a blank line: a text
# (str.format fields in braces) or {table: NAME}, a table of `tables`.  A table maps each
# column's header to its cell, a str.format template over the row's fields: a field that
# is None, missing or not a finite number is written "-"; `!e` writes "-" for an empty
# text too.  A column whose header holds @ repeats for each rise level, @ the level.

summary:
  - >-
    {runs} finished runs: scenarios {scenarios}; labels {labels}; seeds {seeds}; steps
    {steps}; profile {profiles}.
  - >-
    Everything below is measured from the stored runs (`results.csv` and the run folders);
    the paper's numbers appear only in the Table 4/5 comparison and the claims table.
    Variances are sample variances (ddof = 1) across runs.

scenario:
  - "## Scenario {scn}{case}"
  - "### Total scan certainty"
  - "![certainty](certainty_{scn}.png)"
  - "*Figure: total scan certainty over time; {band}.*"
  - >-
    Rise times: steps for the *mean* certainty curve to reach each level; in brackets the
    mean over the runs that reached it and how many did.
  - {table: rise_times}
  - "### Victims"
  - "![victims](victims_{scn}.png)"
  - >-
    *Figure: (a) victims found and (b) victims deceased over time ({band}); (c) the step of
    each victim's first detection and (d) its health then, one point per detected victim
    over all runs (box from 3 points of more than one run).*
  - >-
    Found alive / found dead: health above 0 / equal to 0 at the first detection; deceased
    before found: found dead, or died and never found (with the health frozen at detection,
    the default, this is everyone deceased at the end).
  - {table: victims}
  - "### Decision time and conflicts"
  - "![decision time](decision_time_{scn}.png)\n![conflicts](conflicts_{scn}.png)"
  - >-
    *Figures: mean decision time per step (CPU seconds where every run recorded them; bar:
    mean over the runs, points: the runs, log scale); steps with a search conflict per run
    (points: the runs, box from 3 runs, red line: mean).*
  - {table: decision_time}

supervisor:
  - >-
    Supervisor calls (from metrics.json `solver_stats`): solve time per call, failures (the
    local paths stayed in force), mean gap where the backend reports a bound, mean gain of
    the objective over the warm start.
  - {table: supervisor}

borrowed:
  - >-
    Runs of {labels} are those of scenario `{source}` (this variant does not change them).

case_paths:
  - "### Paths and detections ({scn})"
  - "![paths](case_paths_{scn}.png)"
  - >-
    Detection table (like the paper's Table 6) for the smallest seed: health at the end of
    the run, number of visits (a robot coming to share the victim's cell), detections as
    robot@step (first one first), health at the first detection. With the health frozen at
    detection (the default) the health at the end of a detected victim is its health at
    detection, as in the paper's Table 6.
    [`case_detections_{scn}.csv`](case_detections_{scn}.csv)

table4:
  - "### Table 4 and Table 5 beside the paper"
  - >-
    Steps to reach each level of total scan certainty: the paper's Table 4, the step at which
    the mean curve over the runs reaches it, and the median over the runs that reached it
    (how many of all did). '-': not within the run. Decision times: Table 5 (MATLAB, the
    authors' PC) and the mean here (this machine, {clock}; only ratios compare).
  - {table: table4}

story:
  - "### The paper's story, seed by seed ({scn})"
  - >-
    Each statement of the paper's narrative checked in every run: in how many seeds it
    holds per controller, beside what the paper says (the claims table judges the share with
    its Wilson interval). Per seed: [`case_stories_{scn}.csv`](case_stories_{scn}.csv).
  - {table: story}
  - "Narrative of seed {seed}:"

table6:
  - >-
    Table 6 beside seed {seed} (paper / here); the health is compared where the detection
    step (or no detection) is the paper's. All seeds: [`table6_{scn}.csv`](table6_{scn}.csv).
  - {table: table6}

not_kept:
  - >-
    *The run folders of this study are not kept: the claims below were judged again from
    the stored tables (results.csv, detections.csv, certainty_over_time.csv, the
    case_stories CSVs) by the rule above; the scenario sections are those written from the
    run folders.*

rule:
  - >-
    **How the verdicts are given (one rule for every claim).** Runs are compared seed by
    seed (both controllers see the same world). Each comparison gives the mean paired
    difference (or the geometric-mean ratio, or the difference of variances) with a 95 %
    bootstrap confidence interval (BCa, 9999 resamples, fixed seed), the paper's effect on
    the same scale where the paper gives numbers, and a two-sided Wilcoxon signed-rank
    p-value (variances: a paired permutation test); the test is on the ranks of the
    differences and the interval on their mean, so near the 5 % level one of them can
    exclude no effect while the other does not. Each distinct test is made once and belongs
    to one family: one family per claim, one for Table 4, one for the tests against
    constants; p-values are Holm-corrected within their family, and the family is named
    beside each. A comparison *agrees* when the corrected p-value is below 0.05, the
    difference goes the paper's way and the paper's effect lies inside the interval (widened
    by the paper's margin where it states one); it *agrees in direction only* when
    significant the paper's way with the paper's effect outside the interval; it *disagrees*
    when significant the other way, or when the interval excludes the paper's effect without
    being significant (the paper's effect is excluded); it is *inconclusive* when the
    interval holds both no effect and the paper's effect. A claim that two things are
    comparable is tested for equivalence (TOST: two one-sided Wilcoxon tests against the
    stated margin): it agrees when the corrected TOST p-value is below 0.05 and disagrees
    when the interval lies wholly outside the margin. Each comparison also gives the
    smallest effect detectable with 80 % power (paired t-test, level 0.05, the measured
    spread). A claim's verdict is its main (first) comparison's; it *agrees* only if every
    tested part agrees, and is *partly* right when the main part agrees and another part
    does not. A story element of a case ("X happens") is judged by the share of runs of the
    controller the paper speaks of in which it holds, with a 95 % Wilson interval: it agrees
    when the interval lies on the paper's side of {typical:.0%} (what typically happens),
    disagrees when it lies on the other side. With fewer than {min_pairs} seeds, runs
    shorter than the paper's, or seeds that give identical runs (effective n = 1), nothing
    is tested.

glance:
  - "## Verdicts at a glance"

single_seed:
  - >-
    This study has a single seed: no claim gets a verdict (a paired test needs several
    seeds); the measured numbers and the story elements are shown for reading, not judged.

against:
  - >-
    **Significant against the paper** (the study's own findings; each test once, Holm
    within its family):

claims:
  - "## The paper's claims and what this study measured"

no_claims:
  - "No claim of the paper applies to the controllers of this study."

identical_seeds:
  - >-
    **Scenario `{scn}`: the {n} seeds give identical runs** (nothing random changes between
    them): effective n = 1, nothing is tested and the story proportions count one run.

claims_rows:
  - >-
    Each row: the paper's claim (its words and section), the measured means (C cooperative,
    S selfish, P pure MPC, A ACS, E exhaustive), every comparison (a vs b: the effect with
    its 95 % interval, the paper's effect on the same scale, raw p-value and Holm p-value
    within the named family, the smallest effect detectable with 80 % power) and the
    verdict by the rule at the top. Per seed: [`outcomes.csv`](outcomes.csv); every
    comparison: [`comparisons.csv`](comparisons.csv).

families:
  - >-
    **Test families** (Holm within each; distinct tests per family): {families}. {dup}
    comparisons repeat a test of an earlier family and reuse its p-value.

across:
  - "## Claims across scenarios"
  - >-
    The verdict of each claim in each scenario (the first, `{base}`, is the reference). A
    conclusion *survives* a change when it agrees both in the reference and under the
    change. Holm within each family, as stated above.

deviations:
  - "## Deviations from the paper"
  - >-
    Where this model departs from the paper's text, under the profile(s) of these runs
    (docs/deviations.md adds every point where the paper is silent or ambiguous;
    `studies/sensitivity.yaml` varies each marked choice alone).

value:
  - "## {title}"

value_no_offline:
  - "Offline columns are empty: {why}."

value_offline:
  - >-
    Offline: {n} supervisor {problems} dumped by the runs with solver `{src}`{per_run}, each
    solved by every backend at budgets {budgets} ({clock}):
    [`offline/compare.csv`](../offline/compare.csv),
    [`offline/compare_summary.csv`](../offline/compare_summary.csv).

value_columns:
  - >-
    Closed loop: over the seeds, the final total scan certainty and the victims found alive
    (mean and 95 % bootstrap interval), the mean decision time per step, supervisor failures
    over calls, and how many runs called the supervisor at all (a run without a call is the
    same for every backend). Offline, on the dumped problems at the same budget: J / best J
    (mean over the problems of J over the best J any backend found at any budget), the share
    of solves proved optimal (gap within the backend's tolerance), the median of the gaps
    the backends prove (over the solves with a bound of their own, n in brackets) and the
    share of solves with such a bound.

value_table:
  - "### Budget `{budget}` (scenario `{scn}`)"
  - {table: value}
  - "Table: [`{csv}`]({csv})."

value_figure:
  - "![closed loop vs offline]({figure})"
  - >-
    *Figure: closed-loop final certainty (mean over the seeds, bar: 95 % bootstrap
    interval) against the offline J / best J, one point per backend (colour) and budget
    (marker).*

tables:
  status: {run: "{run}", status: "{status}", why: "{why}"}
  rise_times:
    label: "{label}"
    runs: "{runs}"
    "final [%]": "{final_certainty_mean:.1f} ± {final_certainty_std:.1f}"
    "@ %": "{r@_of_mean_curve:d} ({r@_mean:.0f}, {r@_reached}/{runs})"
  victims:
    label: "{label}"
    runs: "{runs}"
    "found (mean, var)": "{found_mean:.2f}, {found_var:.3g}"
    "found alive / dead (mean)": "{found_alive_mean:.2f} / {found_dead_mean:.2f}"
    "deceased (mean, var)": "{deceased_mean:.2f}, {deceased_var:.3g}"
    "deceased before found (mean)": "{deceased_before_found_mean:.2f}"
    "detection step (mean, median)": "{det[step_mean]:.1f}, {det[step_median]:.1f}"
    "health at detection (mean, min)": "{det[health_mean]:.1f}, {det[health_min]:.1f}"
  decision_time:
    label: "{label}"
    "mean decision time per step [s]": "{mean_decision_time_s:.4g}"
    "CPU [s]": "{mean_decision_cpu_s:.4g}"
    "conflict steps (mean, var)": "{conf[conflict_steps_mean]:.1f}, {conf[conflict_steps_var]:.3g}"
    "supervisor calls (mean)": "{supervisor_calls_mean:.1f}"
    "wall time per run [s]": "{wall_time_s_mean:.3g}"
  supervisor:
    label: "{label}"
    calls: "{calls}"
    failures: "{failures} ({failure_percent:.1f} %)"
    "solve time mean / max [s]": "{solve_time_mean_s:.3g} / {solve_time_max_s:.3g}"
    gap: "{gap_mean:.3g}"
    gain: "{gain_over_warm_mean:.3g}"
    statuses: "{statuses}"
  table4:
    controller: "{controller}"
    "@ %: paper / mean curve / median (reached)": "{paper@} / {curve@:d} / {median@:.0f} ({reached@}/{runs})"
    "decision time [s]: paper / here": "{paper_time:.1f} / {time:.3g}"
  story: {statement: "{text}", selfish: "{selfish}", cooperative: "{cooperative}"}
  table6:
    controller: "{label}"
    seed: "{seed}"
    victim: "{victim}"
    "health state": "{paper_health:.2f} / {health:.2f}"
    visits: "{paper_visits} / {visits}"
    "detection step": "{paper_detection_step} / {detection_step}"
    "health matches": "{matches}"
  value:
    backend: "{name}"
    "runs with a call": "{runs_cell}"
    "final certainty [%]": "{final_certainty_cell}"
    "found alive": "{found_alive_cell}"
    "decision time per step [s]": "{mean_decision_time_s:.3g}"
    "failures / calls": "{calls_cell}"
    "offline J / best J": "{j_over_best_j:.4f}"
    "proved optimal": "{share_proved:.0%}"
    "median proven gap (n)": "{gap_cell}"
    "with a bound": "{share_with_bound:.0%}"
  claims:
    where: "{where}"
    "paper says": "{says}"
    "measured here": "{measured}"
    comparisons: "{comparisons!e}"
    verdict: "**{verdict}**"
    note: "{note!e}"
