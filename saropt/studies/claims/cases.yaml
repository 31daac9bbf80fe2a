# The paper's claims about the structured cases (section 4.3), as data.
# certainty: cooperative's final total scan certainty S(T) over selfish's, the paper's
#   relative increase (e.g. 0.172 for +17.2 %); the paper's effect in this study's units
#   is that share of selfish's measured mean. `gained` adds the same comparison on the
#   certainty gained during the run, S(T) - S(0).
# stories: each statement of the narrative, its predicate (by name, in
#   saropt.studies.cases.PREDICATES) and what the paper says for each controller
#   (true / false / null: not said). It is judged by how often it holds in the runs of
#   the controller the paper speaks of (a proportion with its Wilson interval).
# pairs: statements about the selfish and the cooperative run of one seed (frequency only).
source: "section 4.3, structured cases"
cases:
  1:
    steps: 9
    certainty: {quote: "+17.2 %", relative: 0.172}
    stories:
      - {key: v1_both_at_3, text: "v1 detected by both robots at step 3", selfish: true, cooperative: false}
      - {key: a2_v1_at_3, text: "a2 detects v1 at step 3", selfish: true, cooperative: true}
      - {key: a1_v2, text: "a1 detects v2 (is redirected to v2)", selfish: false, cooperative: true}
      - {key: a1_v2_at_5, text: "a1 detects v2 at step 5", selfish: false, cooperative: true}
      - {key: v2_found, text: "v2 is detected", selfish: false, cooperative: true}
  2:
    steps: 9
    certainty: {quote: "almost 4 times (+300 %)", relative: 3.0, gained: true}
    note: "v1 is 4 moves from a2 and closer to the robots than E': with closer counted in moves, 81 cells are certain at the start in any layout that fits the text and the ratio of the totals is at most 2.8 (Euclidean: 4.6); the certainty gained is tested as well"
    stories:
      - {key: both_v1_at_4, text: "both robots visit v1 at step 4", selfish: true, cooperative: false}
      - {key: a2_v1_at_4, text: "a2 visits v1 at step 4", selfish: true, cooperative: true}
      - {key: a1_skips_v1, text: "a1 never visits v1", selfish: false, cooperative: true}
      - {key: a1_in_E, text: "a1 enters E'", selfish: null, cooperative: true}
      - {key: same_paths, text: "after both visited v1 the robots follow identical paths", selfish: true, cooperative: false}
    pairs:
      - {key: v1_equally_fast, text: "v1 is first detected at the same step with both controllers"}
  3:
    steps: 10
    certainty: {quote: "+18.7 %", relative: 0.187}
    stories:
      - {key: a1_v1_at_2, text: "a1 detects v1 at step 2", selfish: true, cooperative: false}
      - {key: a2_v1_at_5, text: "a2 detects v1 at step 5", selfish: true, cooperative: true}
      - {key: v2_found, text: "v2 is detected", selfish: false, cooperative: true}
      - {key: a1_v2_at_10, text: "a1 detects v2 at step 10", selfish: false, cooperative: true}
  4:
    steps: 10
    certainty: {quote: "+29.8 %", relative: 0.298}
    stories:
      - {key: a1_E1, text: "a1 enters E'1", selfish: true, cooperative: true}
      - {key: a2_E1, text: "a2 enters E'1", selfish: true, cooperative: null}
      - {key: a2_E2, text: "a2 enters E'2", selfish: false, cooperative: true}
      - {key: a2_mostly_E2, text: "a2 spends more steps in E'2 than in E'1", selfish: false, cooperative: true}
  5:
    steps: 35
    certainty: {quote: "+27.6 %", relative: 0.276}
    stories:
      - {key: both_v3, text: "both robots visit v3", selfish: true, cooperative: false}
      - {key: both_v2, text: "both robots visit v2", selfish: true, cooperative: false}
      - {key: two_double, text: "exactly 2 victims visited twice or more", selfish: true, cooperative: false}
      - {key: none_double, text: "no victim visited twice", selfish: false, cooperative: true,
         note: "Table 6 shows v3 visited twice under the cooperative controller, the text says no victim is visited twice"}
      - {key: four_undetected, text: "exactly 4 victims undetected", selfish: true, cooperative: false}
      - {key: only_v1_undetected, text: "v1 is the only undetected victim", selfish: false, cooperative: true}
      - {key: v4_dies, text: "v4 dies", selfish: true, cooperative: false}
      - {key: none_dies, text: "no victim dies", selfish: false, cooperative: true}
      - {key: a1_v4, text: "a1 detects v4", selfish: false, cooperative: true}
      - {key: a2_v3, text: "a2 detects v3", selfish: true, cooperative: true}
      - {key: v5_v6_found, text: "v5 and v6 are detected", selfish: false, cooperative: true}
    # Table 6: per controller, victim -> [health state at the end, visits, detection step]
    table6:
      selfish: {v1: [6.94, 0, null], v2: [24.9, 2, 10], v3: [17.97, 2, 3], v4: [0.0, 0, null],
                v5: [6.94, 0, null], v6: [6.94, 0, null]}
      cooperative: {v1: [6.94, 0, null], v2: [17.2, 1, 22], v3: [14.34, 2, 8], v4: [6.03, 1, 11],
                    v5: [21.87, 1, 15], v6: [11.15, 1, 30]}
