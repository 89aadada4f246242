"""The independent truth simulator (physical units, its own physics and solver) and the
simulated bench run with its instruments: realistic data to test the estimator against."""
