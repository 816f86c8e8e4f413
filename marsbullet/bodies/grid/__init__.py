"""The grid body: one cell per tick, sensing is a radius on the grid, comms a distance rule."""
