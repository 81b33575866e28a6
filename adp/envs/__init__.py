"""The ADP gymnasium environment ``ADPNav-v0`` and its action modes."""
