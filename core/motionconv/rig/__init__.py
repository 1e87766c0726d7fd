"""Rigs: humanoid roles and naming schemes, mapping files, pairing two skeletons, and
retargeting a motion onto another skeleton. Uses the model only; reads no file."""
