"""Materials: creep terms of the viscoelastic half-space, relaxation Prony series and their exact
conversion, fits to DMA master curves, time-temperature shifts."""
