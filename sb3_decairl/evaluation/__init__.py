"""The paper's metrics (learned behaviour accuracy, adverse interactions, team precision/recall, episode reward),
evaluation with action masks, and the callbacks that report them during training."""
