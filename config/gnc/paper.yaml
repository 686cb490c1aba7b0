# The paper's GNC: the guidance and controller exactly as the paper describes them. It sets
# nothing, so config/nodes/control.yaml and the scenario's own guidance options apply: the KD-tree
# reference, an upright attitude reference, the SLSQP allocation and the fuel-optimal plan to the
# target. Each piece stays selectable on its own (run_all.py --allocation, --reference; the
# offline runner's -p name=value).
name: paper
description: >-
  Lu & Chen's guidance and control: fuel-optimal plan with the searched time of flight, KD-tree
  reference, upright attitude, SLSQP allocation.
