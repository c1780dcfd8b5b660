"""The model bundled with the package: params.npz (parameters only), card.json (how it was trained and
what it scored) and skeleton.bvh (the training skeleton at rest). Read it with
``jaxstyle.inference.load_pretrained()``; replace it with ``python -m jaxstyle.export --ckpt RUN_DIR``.
"""
