"""Real-data adapters (docs/real_data.md).

    shapenet.py   ShapeNetCore v1 / v2 trees -> rendered into the `pcfi synth` format (`pcfi render`)
    pix3d.py      Pix3D (pix3d.json): Pix3DDataset, the chair subset with GT in the view object frame
    folder.py     a plain folder of photos + masks: FolderDataset (unlabeled)
    meshes.py     OBJ loading with part ids (trimesh scenes), shared by ShapeNet and Pix3D
    view_crop.py  square crop around the mask, resized to S, carrying K (geometry.crop)

Photos and masks are decoded by io.images, the one reader `pcfi reconstruct` uses too.
Nothing is imported here: each module pulls in only what it needs (torch only for the Datasets).
"""
