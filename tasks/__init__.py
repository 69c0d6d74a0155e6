"""Task configs: one small module per task, each defining ``TASK: ftnet.config.TaskCfg``."""
