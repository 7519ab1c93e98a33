"""Tiny scenes of the tool tests (tests/tools): a periodic shear and a cemented biaxial test on
60 disks, each with its [sample], as TOML text with %(dir)s for the test's folder."""

MATERIALS = """
[[materials]]
name = "grain"
[[materials]]
name = "wall"
[[laws]]
a = "grain"
b = "grain"
friction = 0.4
rolling_friction = 0.1
bond_strength = %(bond)s
[[laws]]
a = "grain"
b = "wall"
friction = 1.0
"""
SHEAR = MATERIALS % {"bond": 0.0} + """
[sample]
file = "%(dir)s/prepared/tiny_shear.sample.h5"
material = "grain"
wall_material = "wall"
count = 60
d_min = 0.6
d_max = 2.4
width = 8.0
periodic = true
[sample.relaxation]
dt = 1e-3
[shear]
pressure = 1e6
velocity = 2.5
ramp_time = 0.0
gamma = 0.05
analysis_every = 1
[solver]
dt = 5e-4
criterion = "sum_n"
tolerance = 1e-4
[output]
file = "tiny_shear.h5"
frame_every = 20
contacts_every = 20
observables_every = 1
progress_seconds = 0
"""
BIAXIAL = MATERIALS % {"bond": 1e6} + """
[sample]
file = "%(dir)s/prepared/tiny.sample.h5"
material = "grain"
wall_material = "wall"
count = 60
d_min = 1.0
d_max = 2.0
width = 8.0
seed = 5
[sample.relaxation]
dt = 1e-3
[biaxial]
pressure = 1e6
v_max = 2.0
ramp_time = 0.1
axial_strain = 0.01
average_steps = 50
confine_max_steps = 1000
[solver]
dt = 2e-4
tolerance = 1e-3
[output]
file = "tiny.h5"
frame_every = 200
contacts_every = 200
observables_every = 5
progress_seconds = 0
"""
