"""Studies built on parapath: the paper reproduction, the Delta cycle, sweeps."""
