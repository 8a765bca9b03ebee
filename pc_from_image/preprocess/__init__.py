"""A photo + mask -> the network's input, shared by `pcfi reconstruct` (inference) and the folder
data set (data.adapters.folder), so both feed the network exactly the same pixels, mask and K.

    prepare.py   prepare(): orientation, mask, focal length, square crop, resize, normalisation;
                 Preprocessing (what the weights expect), FocalOptions, Prepared, auto_mask (--mask auto)
    sources.py   where a photo and its mask come from: a file, a PIL image or a numpy array
    grabcut.py   the GrabCut mask behind `--mask auto`

It sits below both inference and data (tests/test_layering.py) and imports only geometry and io.
The old module paths pc_from_image.inference.prepare / .sources / .grabcut re-export these.
"""
