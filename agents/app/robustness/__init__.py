"""``tether-rl robustness``: every policy over sensor noise (:mod:`.run`), and its report (:mod:`.summary`)."""
