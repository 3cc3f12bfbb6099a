"""The tether models: pure dynamics of the end mass on a rigid or an elastic tether, with no RL import."""
