"""Writing: the model into an FBX scene's node tree (skeleton, take, skinned figure)."""
