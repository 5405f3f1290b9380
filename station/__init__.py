"""The simulated hardware: Drake station Diagrams built from typed scenarios.

``objects`` (the object table and its generated SDF), ``layout`` (station geometry),
``scenario`` (YAML configs), ``builder`` (``build_station``), ``suction``, ``perception`` and
``observation`` (what the planner sees), ``simulate`` (idle runs, Meshcat recordings).
"""
