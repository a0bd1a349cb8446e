"""Synthetic SURVISHNO-like contests with exact ground truth.

- :mod:`harness.synth.zebra` -- the zebra tape and the optical probe's TTL signal;
- :mod:`harness.synth.phone` -- what a phone's audio input does to a signal;
- :mod:`harness.synth.c1` -- the hypnotic fan (rotor rendering, speed profile, truth);
- :mod:`harness.synth.c2` -- the shaken beam (beam rendering, shaker profile, truth);
- :mod:`harness.synth.contest` -- writing a whole contest folder (``harness synth``).
"""
