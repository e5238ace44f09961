"""The ground segment: what the operators know and send (timing fits, templates, uplinks, the flight
load), and the ground-side tools on real data (TZR conversion, the TOA pipeline, PINT helpers).

It may look at the truth (the ground observes the real pulsars); it never imports the hosts or the
command line.
"""
