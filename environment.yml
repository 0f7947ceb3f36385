# Conda environment (conda-forge) for the bird-flight workbench.
#   conda env create -f environment.yml && conda activate bird-flight-workbench
#   python -m pip install --no-deps -e .
# The lists below equal pyproject.toml's dependencies and its optional
# dependencies (lessons, test, sweep); tests/test_packaging.py fails when they drift.
name: bird-flight-workbench
channels:
  - conda-forge
dependencies:
  - python>=3.11
  - pip
  # runtime
  - numpy>=2.0
  - scipy>=1.11
  - casadi>=3.6
  - matplotlib>=3.8
  - ipywidgets>=8.1
  - pyvista>=0.43
  - imageio>=2.31         # animations: GIF
  - imageio-ffmpeg>=0.4.9 # animations: MP4 (bundles ffmpeg)
  - tqdm>=4.66            # progress bars of workbench fly
  - pygltflib>=1.16       # workbench export --format glb
  # lessons
  - jupyterlab>=4
  - ipykernel>=6
  - otter-grader>=7,<8
  - pandas>=2             # lesson 10's table of flights
  - trame-pyvista>=0.3.6,<0.4   # viz.interactive: pyvista's trame backend (lessons 05, 07)
  - trame>=3.9,<5
  - trame-vtk>=2.11.16,<3
  - trame-vuetify>=3.2.5,<4
  - anywidget>=0.9
  - nest-asyncio2>=1.7
  - jupyter-server-proxy>=4.1   # the view through JupyterLab's address
  # test
  - pytest>=8
  - pinocchio>=3
  - hypothesis>=6
  - nbmake>=1.5
  - nbclient>=0.10
  - playwright-python>=1.45
  - voila>=0.5,<0.6
  # sweep (workbench sweep, lesson 12; also in the test and lessons extras)
  - dask>=2024.4
  - distributed>=2024.4
  - pyarrow>=14
  # mutation testing (benchmarks/mutation.py)
  - mutmut==3.10.0
