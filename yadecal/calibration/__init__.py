"""The calibration layer: what is asked (problem); one local model over every test (model,
locus_model); the evidence, its budget and journal (evidence, journal); the state machine that
decides (calibrator, with moves and diagnosis); what it found (outcome, identification); the
pilot and plan (plan); the glue to YADE and the output files (run, plots), the material
card a user's scene imports (card) and the one-page report with final/'s figure (report).

It may import the line and sim layers and the config; only `run` knows YADE exists.
"""
