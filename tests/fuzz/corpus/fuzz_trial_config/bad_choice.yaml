servo:
  wrist:
    matcher:
      type: superglue
