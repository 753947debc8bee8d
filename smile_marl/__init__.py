"""smile_marl: decomposed deep RL for robot control (SMILE), one agent per MuJoCo joint."""

__version__ = "0.1.0"
