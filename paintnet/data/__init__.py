"""Programs, preprocessing, λ-segments and the training dataset."""
