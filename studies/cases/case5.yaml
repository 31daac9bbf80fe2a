# Case 5 of section 4.3 as the paper shows it: one run per controller, the
# victims still (see scenarios/case5.yaml for the layout and the choices), under
# both profiles (docs/profiles.md).  case5_seeds.yaml runs it over 20 seeds with
# the paper's p_s = 0.6.
name: case5
description: "Section 4.3, case 5: combined scenario"
base: scenarios/case5.yaml
scenarios:
  - {name: case5}
  - {name: case5-paper, overrides: {profile: paper}}
seeds: [0]
steps: 35
controllers: [selfish, cooperative]
