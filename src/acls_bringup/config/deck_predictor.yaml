# deck_predictor_node parameters (ROS 2 params file). The predictor follows the scenario (grid, horizon, rates).
deck_predictor_node:
  ros__parameters:
    use_sim_time: true
