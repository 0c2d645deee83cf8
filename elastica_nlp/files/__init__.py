"""Files: atomic result files, strict readers of data files, the output folder's lock, checkpoints."""
