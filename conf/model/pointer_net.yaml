# The Pointer-Network locomotion policy (models/pointer_net.py; paper App. B): an LSTM encoder over the
# available stones, an LSTM decoder and 8 additive-attention pointers into the stones; 29 493 parameters
# (the paper states 31 521: see PointerNet's docstring). Its parameters and defaults are PointerNetConfig
# there. Trained by +experiment=stones_train_pointer_net.
defaults:
  - /schema/model/pointer_net@_here_
  - _self_
name: pointer_net
