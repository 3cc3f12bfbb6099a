"""What a policy can measure: angle and reel sensors, and the estimators that rebuild the state from them."""
