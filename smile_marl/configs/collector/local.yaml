# Collection in the trainer process (TorchRL's Collector over the batched env): the default.
name: local
