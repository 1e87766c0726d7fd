"""The feet, for any motion: where a foot is planted (``contact``), a foot's points and
heading (``geometry``), and toes that bend at the floor (``toes``). The retarget uses them
for a source and a target; they know nothing of retargeting."""
