"""Bodies that execute the mission brain's decisions: ``grid`` (the paper's ABM) and ``physics``."""
