"""The truth: what really happens to the craft, the pulsars and the instrument.

The flight software never sees any of it; nothing here imports the ground segment, the hosts, the
analysis or the command line.
"""
