import cv2
import numpy as np
import pytest


@pytest.fixture
def picture_folder(tmp_path):
    """Six 160x120 pictures of one orange box that moves a pixel a picture, YOLO labels."""
    folder = tmp_path / "pictures"
    folder.mkdir()
    for i in range(6):
        image = np.full((120, 160, 3), 80, np.uint8)
        cv2.rectangle(image, (40 + i, 40), (80 + i, 90), (0, 200, 255), -1)
        cv2.imwrite(str(folder / f"p{i}.jpg"), image)
        (folder / f"p{i}.txt").write_text(f"0 {(60 + i) / 160:.4f} 0.5417 0.25 0.4167\n")
    return folder
