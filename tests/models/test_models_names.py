"""A model's class names and its class count agree."""


def test_names_follow_a_changed_class_count():
    from uadlib.models import build_model

    assert build_model("uad-yolov8-v4.yaml").names == ["obstacle"]  # the YAML's own names at its nc
    model = build_model("uad-yolov8-v4.yaml", nc=2)
    assert model.names == ["0", "1"]  # the YAML's one name cannot name two classes
