# The envelope of envelope.yaml with model errors: half the draws fly a vehicle whose dry mass
# and thrust differ from the profile guidance and control believe (the ranges of envelope.yaml).
name: envelope-errors
extends: envelope
description: >-
  As envelope, and half the draws with a dry-mass error of up to 5 % and a thrust calibration
  error of up to 3 % in the simulated vehicle only.
plant:
  fraction: 0.5
