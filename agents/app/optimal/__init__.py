"""``tether-rl optimal``: the optimal reference per episode (:mod:`.run`) and reading it back (:mod:`.reference`)."""
