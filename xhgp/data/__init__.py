"""nuScenes-format data: the devkit's tables read into typed Scenes (agents, lane nodes, the recorded
traversal), their cache, and the shipped demo town."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.data",
    {
        "Scene": "xhgp.data.scene",
        "SceneProvider": "xhgp.data.provider",
        "Dataset": "xhgp.data.provider",
        "SceneExtractor": "xhgp.data.nuscenes",
        "demo_dataroot": "xhgp.data.demo",
    },
)
