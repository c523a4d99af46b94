"""Training: configs and presets, the trainer, checkpoints, device/precision, DDP, logs.

Public API::

    from paintnet.train.config import TrainConfig, PRESETS, build_config
    from paintnet.train.loop import train
    from paintnet.train.checkpoint import load_checkpoint, save_checkpoint
"""
