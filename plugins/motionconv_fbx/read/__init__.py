"""Reading: a node tree into a scene, its skeleton, takes and curves, into the model."""
