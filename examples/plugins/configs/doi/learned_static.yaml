# learned_static (examples/plugins/smile_plugin_example.py): one learned graph for every state,
# with an entropy penalty that makes it sparse. Needs plugins=[.../smile_plugin_example.py].
method: learned_static
kwargs:
  sparsity: 0.01
