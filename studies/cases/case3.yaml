# Case 3 of section 4.3 as the paper shows it: one run per controller, the
# victims still (see scenarios/case3.yaml for the layout and the choices), under
# both profiles (docs/profiles.md).  case3_seeds.yaml runs it over 20 seeds with
# the paper's p_s = 0.6.
name: case3
description: "Section 4.3, case 3: exploitation of perception fields"
base: scenarios/case3.yaml
scenarios:
  - {name: case3}
  - {name: case3-paper, overrides: {profile: paper}}
seeds: [0]
steps: 10
controllers: [selfish, cooperative]
