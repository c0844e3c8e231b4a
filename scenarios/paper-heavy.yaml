# paper-squeeze with an object three times heavier: a 1 kg block of the same silicone. Its
# weight needs a firmer grip: friction carries mu (F1 + F2), so the grip is held at 4 mm
# penetration (about 20 N per finger) and squeezed over 3-5 mm. The paper-squeeze grip would
# let it slip at every release (8 N of friction against 9.8 N of weight).
base: paper-squeeze
name: paper-heavy
description: >
  As paper-squeeze, with a 1 kg object gripped firmer (4 mm penetration, squeezed over 3-5 mm).
object:
  mass: 1.0 kg
operator:
  hold_width: 52 mm
  grip:
    - {start: 5 s, duration: 140 s, frequency: 0.25 Hz, amplitude: 2 mm, ramp: 2 s}
