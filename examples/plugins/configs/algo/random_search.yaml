# Basic random search (ARS V2) on a linear policy for the whole robot (use with env.view=robot
# doi=none). Needs plugins=[.../smile_plugin_example.py], which registers the rule and its
# schema (RandomSearchConfig: every key, its default and bounds); the group starts from it.
defaults:
  - schema/random_search@_here_
  - _self_
