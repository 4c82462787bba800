"""The per-frame scene pipeline: support planes, object candidates, their classes (model
database and learned rules), pictures and the evaluation against ground truth."""
