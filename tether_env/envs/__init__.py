"""The Gymnasium front ends (single, vector, capture) and the learning agent's interface wrappers."""
