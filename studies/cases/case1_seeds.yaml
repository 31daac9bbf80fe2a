# Case 1 of section 4.3 as a distribution: the layout of scenarios/case1.yaml
# with the paper's victims' walk (p_s = 0.6) over 20 seeds, under both profiles.
# The report gives in how many seeds each statement of the paper's story holds.
name: case1-seeds
description: "Section 4.3, case 1 over 20 seeds with p_s = 0.6"
base: scenarios/case1.yaml
scenarios:
  - {name: case1, overrides: {victims: {stay_probability: 0.6}}}
  - {name: case1-paper, overrides: {profile: paper, victims: {stay_probability: 0.6}}}
seeds: {start: 1, count: 20}
steps: 9
controllers: [selfish, cooperative]
