"""From motions to training examples: library reader, preprocessing, segmentation, splits."""
