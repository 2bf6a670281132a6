"""Physics simulation of the pick experiment (MuJoCo).

``scene`` builds Justina, a table and one catalogue object with servo-like
actuators; ``camera`` ray-casts the head Kinect into a camera-frame cloud;
``plan`` plans a pick with one of three strategies; ``trial`` executes it in
physics and judges it; ``experiment`` runs the thesis' objects x trials grid
and its statistics.
"""
