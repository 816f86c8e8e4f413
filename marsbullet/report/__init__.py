"""Tables and figures drawn from run records (never imported by the simulation itself)."""
