"""The reinforcement-learning task on the dynamics: action scaling, observation, reward, capture, termination."""
