# YOLOv8n's neck and head on EfficientNet-Lite0's stages (camservo.detect.lite0).
# Layer 0 returns [input, stride 4, 8, 16, 32]; the Index layers pick strides 8, 16, 32.
nc: 1
scales:
  n: [0.33, 0.25, 1024]
backbone:
  - [-1, 1, TorchVision, [320, camservo_lite0, imagenet, True, 0, True]]  # 0
  - [0, 1, Index, [40, 2]]  # 1: P3/8
  - [0, 1, Index, [112, 3]]  # 2: P4/16
  - [0, 1, Index, [320, 4]]  # 3: P5/32
  - [-1, 1, SPPF, [1024, 5]]
head:
  - [-1, 1, nn.Upsample, [None, 2, "nearest"]]
  - [[-1, 2], 1, Concat, [1]]
  - [-1, 3, C2f, [512]]
  - [-1, 1, nn.Upsample, [None, 2, "nearest"]]
  - [[-1, 1], 1, Concat, [1]]
  - [-1, 3, C2f, [256]]
  - [-1, 1, Conv, [256, 3, 2]]
  - [[-1, 7], 1, Concat, [1]]
  - [-1, 3, C2f, [512]]
  - [-1, 1, Conv, [512, 3, 2]]
  - [[-1, 4], 1, Concat, [1]]
  - [-1, 3, C2f, [1024]]
  - [[10, 13, 16], 1, Detect, [nc]]
