"""Evaluation of trained runs: PCD (:mod:`~paintnet.eval.pcd`) and the split-level report with
paint coverage (:mod:`~paintnet.eval.evaluate`)."""
