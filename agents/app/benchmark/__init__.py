"""``tether-rl benchmark``: policies on the same initial conditions (:mod:`.run`) and its tables (:mod:`.summary`)."""
