"""Evaluation of trained runs: the split-level report of PCD (:mod:`paintnet.losses.pcd`) and
paint coverage (:mod:`~paintnet.eval.evaluate`)."""
