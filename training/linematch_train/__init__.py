"""LineMatch training package: LineMatchGAN-style flow refinement in PyTorch.

Modules: ``model`` (generator, discriminator, in-graph preprocessing, config),
``data`` (dataset reader and patch sampler), ``train`` (training CLI), ``export``
(ONNX export with the contract metadata and a parity check), ``fixture`` (a tiny
model and its inputs/outputs for the Rust parity test).
"""

CONTRACT_VERSION = 1
