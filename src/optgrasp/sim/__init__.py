"""Physics simulation of the pick experiment (MuJoCo): scene, simulated Kinect, trials."""
