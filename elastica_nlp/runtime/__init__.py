"""The running process: Ctrl-C held between steps, progress reports."""
