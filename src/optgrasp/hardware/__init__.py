"""Dynamixel Protocol 1.0 hardware layer.

``protocol`` (packets), ``bus`` (:class:`DynamixelBus` over pyserial),
``servos`` (MX control tables, unit conversions), ``servo_map`` (the TOML
servo map), ``arm`` (:class:`ArmDriver`), ``sim`` (:class:`SimulatedChain`
on a pseudo-terminal)::

    from optgrasp.hardware.arm import ArmDriver
    from optgrasp.hardware.bus import DynamixelBus
    from optgrasp.hardware.servo_map import load_servo_map
    from optgrasp.hardware.sim import SimulatedChain

    smap = load_servo_map()                      # models/justina_servos.toml
    with SimulatedChain(smap) as chain, DynamixelBus(chain.port) as bus:
        arm = ArmDriver(bus, smap, robot.lower, robot.upper, robot.joint_names)
        arm.connect()
        report = arm.execute(trajectory, rate_hz=100)
"""
