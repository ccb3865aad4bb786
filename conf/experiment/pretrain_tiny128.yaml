# @package pretrain
# `python -m ignav.pretrain +experiment=pretrain_tiny128`: tiny pretrained on 128x128 views at the
# quickstart's own encoder size (126); use with encoder=tiny encoder.pretrained=true
# encoder.weights=<out_dir>. (Under ignav.train it only adds the unused `pretrain` node.)
name: tiny128_gridhouse
render_size: 128
image_size: 126
