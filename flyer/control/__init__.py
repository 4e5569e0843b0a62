"""The control tick: pure decision, driven by the daemon."""
