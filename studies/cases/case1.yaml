# Case 1 of section 4.3 as the paper shows it: one run per controller, the
# victims still (see scenarios/case1.yaml for the layout and the choices), under
# both profiles (docs/profiles.md).  case1_seeds.yaml runs it over 20 seeds with
# the paper's p_s = 0.6.
name: case1
description: "Section 4.3, case 1: conflict in victim detection (selfish vs cooperative)"
base: scenarios/case1.yaml
scenarios:
  - {name: case1}
  - {name: case1-paper, overrides: {profile: paper}}
seeds: [0]
steps: 9
controllers: [selfish, cooperative]
