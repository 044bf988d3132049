# contactd configuration of the generated 12-joint arm (config/generate/make_serial12.py):
# the model only; every other key keeps the parameter table's default (as in lwr4plus.yaml).
robot:
  urdf: serial12.urdf
