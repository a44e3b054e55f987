"""The paper's numbers and the scripts that put our results beside them."""
