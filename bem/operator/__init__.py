"""Surface-displacement operators: influence coefficients, box FFTs, near and far fields, the creep filter."""
