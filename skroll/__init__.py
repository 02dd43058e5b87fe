"""skroll: steady-state rolling contact of viscoelastic solid-rubber tires."""
