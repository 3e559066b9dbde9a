"""Target surfaces: the safe expression compiler, implicit/explicit/parametric
surfaces and surfaces of revolution, their projection domain D on the YZ plane,
and the presets of the paper. Imports numpy and scipy only."""
