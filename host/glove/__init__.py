"""glove: the host side of the force-feedback sensor glove.

    glove.client       GloveClient: the glove over a serial port (samples as numpy, motor commands)
    glove.protocol     the wire protocol: FrameDecoder, command encoders, reply parsers
    glove.calibration  readings -> flexion in [0, 1] -> robot joint angles
    glove.recording    demonstrations on disk (NPZ + JSON, atomic), .mat export
    glove.cli          the `glove` command (also `python -m glove`)
    glove.promp        probabilistic movement primitives (pure numpy)
    glove.robot        the MuJoCo iCub, teleoperation backend

Nothing is imported here, so `import glove.promp` pulls in neither pyserial nor the client.
See docs/host.md.
"""

__version__ = "1.0.0"
