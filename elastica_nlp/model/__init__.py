"""What a problem is made of: validated inputs (friction, grid, options) and physical units."""
