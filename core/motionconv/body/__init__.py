"""What a skeleton's joints are: the humanoid roles and the naming schemes that play them,
and world poses of chains of joints. Below grounding and the retarget, which both use it."""
