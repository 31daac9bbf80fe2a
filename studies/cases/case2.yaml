# Case 2 of section 4.3 as the paper shows it: one run per controller, the
# victims still (see scenarios/case2.yaml for the layout and the choices), under
# both profiles (docs/profiles.md).  case2_seeds.yaml runs it over 20 seeds with
# the paper's p_s = 0.6.
name: case2
description: "Section 4.3, case 2: conflict in victim detection and area coverage"
base: scenarios/case2.yaml
scenarios:
  - {name: case2}
  - {name: case2-paper, overrides: {profile: paper}}
seeds: [0]
steps: 9
controllers: [selfish, cooperative]
