"""Learned models: forward models (P1, P2), the CTRNN (P3), training and model files."""
