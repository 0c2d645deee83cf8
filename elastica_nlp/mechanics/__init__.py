"""One equilibrium: contact patterns, the multiple-shooting NLP, Newton on its square system, the
independent verification, saved states, and the shooting baseline."""
