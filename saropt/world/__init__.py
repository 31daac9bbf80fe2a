"""The world layer: grid, sensors (eq. 1-4), victims, maps, layout, scenario, and the view types.

Nothing here imports from the layers above it (controllers, formulations, solvers,
studies, the command line).
"""
