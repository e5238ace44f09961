"""The hosts that join the worlds: the closed loop, the sim-side instrument driver, resets and
burns, record and replay, the timeline, ensembles and where their members run."""
