"""The simulated hardware: Drake station Diagrams built by ``MakeHardwareStation``.

``objects`` (the object table and its SDF), ``layout`` (station geometry), ``package`` (the
model package ``knowno_drake``, generated from both), ``scenarios/*.yaml`` (one Drake
scenario per station) read by ``hardware``, ``scenario`` (station configs), ``builder``
(``build_station``), ``suction``, ``cameras``, ``perception`` and ``observation`` (what the
planner sees), ``simulate`` (idle runs, Meshcat recordings), ``viewer`` (the one way a
Meshcat is opened: localhost unless asked).
"""
