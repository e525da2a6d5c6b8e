"""Finding the robot: the Detector interface, YOLO training and ONNX inference."""
