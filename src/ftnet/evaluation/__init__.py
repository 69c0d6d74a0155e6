"""Evaluation: Table II's protocols (``protocols``) and their command (``table2``, ``python -m ftnet.eval``), the fault
zoo (``fault_zoo``, ``python -m ftnet.fault_zoo``), the latent analysis and E_phi's readouts (``analysis``), the
plots (``plots``) and sim-to-sim in MuJoCo C (``sim2sim``). May import ``envs``, ``learning`` and the top level;
not ``perf`` or ``viewer``."""
