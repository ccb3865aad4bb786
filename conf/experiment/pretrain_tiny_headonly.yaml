# @package pretrain
# `python -m ignav.pretrain +experiment=pretrain_tiny_headonly`: the random-encoder baseline. The
# seeded random `tiny` stays frozen and only the pair head trains, so its held-out metrics say what
# the random features already hold. (Under ignav.train it only adds the unused `pretrain` node.)
name: tiny_random_headonly
freeze_encoder: true
