"""The adaptive genetic algorithm (DEAP) and its background run with progress,
cancel, pause and checkpoints. Imports studio.assembly."""
