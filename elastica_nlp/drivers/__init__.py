"""Input histories (load-unload cycles, maximal insertion, sinusoids) and reading their paths."""
