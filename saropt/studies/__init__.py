"""Study files and the runner that crosses scenarios, controllers, solvers and seeds."""
