"""The paper's apparatus: its values, its statements, Figs 9-11, `reproduce` and its report."""
