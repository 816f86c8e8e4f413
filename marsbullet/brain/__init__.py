"""The mission brain: decision logic written once over grid cells, run by either body."""
