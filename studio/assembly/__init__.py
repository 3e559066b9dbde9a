"""The assembly simulation: a design's precursor and loads turned into a frame
model, solved, and compared with the target (the error measures, eqs. 9-12).
Imports studio.design and studio.mechanics."""
