"""FBX as a container: the node tree, binary parse and encode, ASCII parse. Knows nothing
of scenes, skeletons or takes."""
