"""Pictures of a motion: preview contact sheets and animations, and the bone mesh that
writers skin so viewers show a figure. Uses the model; matplotlib and trimesh load on use."""
