# Case 4 of section 4.3 as the paper shows it: one run per controller, the
# victims still (see scenarios/case4.yaml for the layout and the choices), under
# both profiles (docs/profiles.md).  case4_seeds.yaml runs it over 20 seeds with
# the paper's p_s = 0.6.
name: case4
description: "Section 4.3, case 4: exploitation of sensor accuracies"
base: scenarios/case4.yaml
scenarios:
  - {name: case4}
  - {name: case4-paper, overrides: {profile: paper}}
seeds: [0]
steps: 10
controllers: [selfish, cooperative]
