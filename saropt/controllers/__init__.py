"""Controllers: what each robot does next (selfish, cooperative, pure MPC, baselines)."""
