"""The fuzz benchmark's input classes, one module each (`benchmarks/fuzz.py` runs them).

Each module has a seeded generator of bad or edge inputs for one reader or command and an
oracle that decides, independently of the code under test, whether an accepted input's result
is right (PINT, astropy, a physical bound or a stated invariant; each module says which).
Outcomes are counted in an `outcomes.Tally`.
"""
