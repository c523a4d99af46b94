"""The main job in one command: ``paintnet demo`` (see :mod:`paintnet.demo.pipeline`)."""
