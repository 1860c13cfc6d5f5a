"""Road height profiles (step, sine, ramp-step-ramp, bump) and the road node."""
