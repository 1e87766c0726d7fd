"""The custom-data keys our USD files carry on the Skeleton prim, shared by the writer and
the reader (so neither imports the other)."""

NAMES_KEY = "motionconv:jointNames"
FPS_KEY = "motionconv:fps"
TIP_PARENTS_KEY = "motionconv:tipParents"
TIP_OFFSETS_KEY = "motionconv:tipOffsets"  # metres, in the joint's frame (BVH End Sites)
