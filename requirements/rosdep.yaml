# rosdep rules for the keys the solartrack packages use that ros/rosdistro does not define.
# On a real ROS 2 Jazzy install, before `rosdep install --from-paths src -y --ignore-src`:
#   echo "yaml file://$PWD/requirements/rosdep.yaml" | \
#     sudo tee /etc/ros/rosdep/sources.list.d/50-solartrack.list && rosdep update
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
python3-pvlib-pip:
  debian:
    pip:
      packages: [pvlib]
  ubuntu:
    pip:
      packages: [pvlib]
python3-zstandard:
  debian: [python3-zstandard]
  ubuntu: [python3-zstandard]
python3-cobs-pip:
  debian:
    pip:
      packages: [cobs]
  ubuntu:
    pip:
      packages: [cobs]
python3-dask-distributed-pip:
  debian:
    pip:
      packages: ['dask[distributed,diagnostics]']
  ubuntu:
    pip:
      packages: ['dask[distributed,diagnostics]']
python3-pyarrow-pip:
  debian:
    pip:
      packages: [pyarrow]
  ubuntu:
    pip:
      packages: [pyarrow]
