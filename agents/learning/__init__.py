"""Learning: the training config, the training loop, the SB3 adapter, the hybrid, model directories and policies."""
