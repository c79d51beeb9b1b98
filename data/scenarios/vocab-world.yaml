# The world the shipped vocabulary is trained on: the office layout with other textures and
# pictures (seed 97), so that evaluation worlds are never seen during vocabulary training.
extends: office
name: vocab-world
description: Office layout with different textures and posters, for training the default vocabulary.
seed: 97
