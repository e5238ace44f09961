"""The world around the flight software and the tools around it, one sub-package per world or role.

Lowest first; each imports only those before it (`tests/test_architecture.py` holds the rules):

    formats    file formats only (OGIP events, orbit files, CCSDS OEM, Tempo2 .tim, templates)
    truth      what really happens: the world, its dynamics, pulsars, clock, light time, photons
    ground     what the operators know and send: timing fits, templates, uplinks, the flight load
    scenario   the scenario schema (each key once), coercion, limits, the narrow specs built from it
    analysis   figures from runs: summaries, consistency, arrival, budgets, paper tables, plots
    loop       the hosts that join the worlds: closed loop, resets, record/replay, ensembles
    cli        the `xnav` command only; nothing imports it
"""
