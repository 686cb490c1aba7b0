# What every node of one run shares with the bringup that started it (guidance, simulator and
# controller declare this file; lander_msgs_py.rosenv names it). run_all.py generates a token per
# run and passes it to its nodes; a node with a token refuses a plan or reset request that does
# not carry the same one, so a participant of another run cannot end an episode.
/**:
  ros__parameters:
    run_token: ""                 # "": no check (a node started by hand serves every request)
