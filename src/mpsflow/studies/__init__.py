"""Studies: several runs of one case (parameters varied) and their comparison."""
