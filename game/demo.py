"""The demo level: the cube-mapping tutorial's scene, built as entities.

World scale is the tutorial's: 16 units per heightmap cell in x and z and 1.25 per height
step, so the 257 x 257 heightmap's vertices run from 0 to 4096; the tutorial places its
camera, light and water with RAW_WIDTH * 16 = 4112, and so do we.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.components import (
    Camera,
    Light,
    Material,
    Mesh,
    Name,
    Skybox,
    Sun,
    Terrain,
    Transform,
    Water,
)
from engine.world import World

RAW_WIDTH = 257
CELL_SIZE = 16.0
HEIGHT_SCALE = 1.25
EXTENT = RAW_WIDTH * CELL_SIZE  # 4112, the tutorial's RAW_WIDTH * HEIGHTMAP_X
WATER_LEVEL = 256 * HEIGHT_SCALE / 3.0
SKY = "cubemaps/sky"
HEIGHTMAP = "heightmaps/terrain.raw"


@dataclass
class CameraStart:
    position: tuple[float, float, float] = (EXTENT / 2.0, 500.0, EXTENT)
    yaw: float = 0.0
    pitch: float = 0.0
    fov: float = 45.0


def build_demo(world: World, camera: CameraStart | None = None, sky: str = SKY) -> None:
    """Create the demo's entities in ``world``; ``sky`` names the cube-map folder."""
    start = camera or CameraStart()
    world.create_entity(
        Name("camera"),
        Camera(position=np.array(start.position), yaw=start.yaw, pitch=start.pitch, fov=start.fov),
    )
    world.create_entity(Name("sky"), Skybox(cubemap=sky))
    world.create_entity(
        Name("daylight"),
        Sun(
            direction=(0.8, -0.14, -0.5),
            colour=(1.0, 0.86, 0.7),
            intensity=1.2,
            cascades=3,
            shadow_resolution=1024,
            shadow_distance=3000.0,
            split_lambda=0.5,
        ),
    )
    world.create_entity(
        Name("sun-lamp"),
        Light(
            position=np.array((EXTENT / 2.0, 500.0, EXTENT / 2.0)),
            colour=(0.9, 0.9, 1.0, 1.0),
            radius=EXTENT / 2.0,
        ),
    )
    world.create_entity(
        Name("terrain"),
        Transform(),
        Mesh("heightmap", HEIGHTMAP, {"cell_size": CELL_SIZE, "height_scale": HEIGHT_SCALE}),
        Material(
            program="terrain",
            textures={"u_diffuse": "textures/rock.png", "u_bump": "textures/rock_normal.png"},
            uniforms={"u_ambient": (0.12, 0.12, 0.14), "u_shininess": 33.0, "u_specular": 0.33},
        ),
        Terrain(),
    )
    half = EXTENT / 2.0
    world.create_entity(
        Name("water"),
        # The tutorial's quad faces -Z; 90 degrees about X turns it face-up across the map.
        Transform(
            position=np.array((half, WATER_LEVEL, half)),
            rotation=np.array((90.0, 0.0, 0.0)),
            scale=np.array((half, half, 1.0)),
        ),
        Mesh("quad"),
        Material(
            program="water",
            textures={"u_diffuse": "textures/water.png", "u_bump": "textures/water_normal.png"},
            cubemaps={"u_cube": sky},
            uniforms={
                "u_ambient": (0.25, 0.25, 0.3),
                "u_shininess": 60.0,
                "u_specular": 0.6,
                "u_reflectivity": 0.6,
                "u_bumpiness": 0.35,
            },
            blend=True,
            depth_write=False,
        ),
        Water(
            repeat=10.0,
            flow_degrees_per_second=1.0,
            planar_reflection=True,
            reflection_scale=0.5,
            fresnel=True,
            shore_depth=20.0,
        ),
    )
