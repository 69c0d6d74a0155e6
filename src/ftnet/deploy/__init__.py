"""Deployment on a Go1 (the paper's Sec. IV, Fig. 2): ``runtime`` (the policy and E_phi at their own rates, the
state machine, the log), ``safety``, ``estimate`` (leg kinematics and odometry from the robot's own sensors),
``codec`` and ``transport`` (the Go1's low-level UDP protocol, this package's or Unitree's SDK), and ``sim_robot``
(a simulated Go1 that speaks that protocol on 127.0.0.1). May import the configs, ``cli`` and the light parts of
``envs`` (constants, the observation layout, the fault model; the scene for the simulated robot), never
``learning`` or ``evaluation``: the runtime runs on the robot's computer without the training stack."""
