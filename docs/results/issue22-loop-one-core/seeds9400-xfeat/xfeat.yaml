servo:
  wrist:
    features: {type: xfeat, weights_dir: /work/shared/models}
    matcher: {type: xfeat_mnn}
  homography:
    features: {type: xfeat, weights_dir: /work/shared/models}
    matcher: {type: xfeat_mnn}
