#!/bin/bash
# The shifted domain of the fine-tuning experiment (docs/results.md, issue 6): other objects (seed 1),
# always-textured high-frequency albedo, darker saturated colours, harsh side light with strong
# highlights, cluttered backgrounds only, and a wider field of view (stronger perspective).
# ELEVATION="[45,70]" also moves the cameras above the training range (-10..40 degrees): a
# viewpoint shift on top of the appearance shift (data_out/shifted-high, docs/results.md).
cd "$(dirname "$0")/.."
exec .venv/bin/pcfi synth --out "${1:-data_out/shifted}" -n "${N:-40}" --views 12 --size 128 --seed 1 -j "${JOBS:-2}" --preview \
  --set render.texture_probability=1 --set 'render.texture_amplitude_range=[0.3,0.6]' --set 'render.texture_frequency_range=[14,30]' \
  --set 'render.saturation_range=[0.6,1.0]' --set 'render.value_range=[0.2,0.6]' \
  --set 'render.ambient_range=[0.02,0.12]' --set 'render.specular_range=[0.5,0.9]' --set render.light_cone_deg=85 \
  --set 'render.background_kinds=["clutter"]' --set 'render.background_weights=[1]' \
  --set 'camera.fov_range_deg=[66,80]' ${ELEVATION:+--set "camera.elevation_range_deg=$ELEVATION"}
