# Defaults of every markers node parameter (docs/visualisation.md); written by tools/sync_params.py from the declarations.
/**:
  ros__parameters:
    scenario: 'default'
    rate: 5.0
    static_period: 2.0
    pheromone_period: 1.0
    robot_radius: 0.08
    perimeter_radius: -1.0
    ring_margin: 0.3
    comm_range: 1.5
    show_comm_range: false
    chirp_lifetime: 1.0
    map_spacing: 0.5
    evaporation_period: 3.0
    pheromone_threshold: 0.02
    swarm_key_file: ''
    swarm_key_window: 5.0
