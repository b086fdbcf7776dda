"""Visualisation: plots (matplotlib); 3-D viewers arrive with the MuJoCo lessons."""
