"""Grounding one motion (a clean-up, not a retarget): its feet's contacts (``feet``), then
one root path over the take (``root_path``), then the legs' fit (``leg_ik``), put together
by ``grounding``; and the measures of a take (``measures``). The retarget and the command
line call it; it calls nothing of theirs."""
