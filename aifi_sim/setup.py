from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'aifi_sim'

data_files = [
    ('share/ament_index/resource_index/packages',
        ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]

# Tank files live inside the python package (aifi_sim/tanks/*.yaml) so that
# editable installs find them through package_data; they are also installed
# to share/aifi_sim/tanks for ROS-style lookups. glob() keeps this working
# while there are none yet.
tank_files = sorted(glob(os.path.join(package_name, 'tanks', '*.yaml')))
if tank_files:
    data_files.append(('share/' + package_name + '/tanks', tank_files))
matrix_files = sorted(glob(os.path.join(package_name, 'tanks', 'matrix', '*.yaml')))
if matrix_files:   # the evaluation's tank matrix (aifi evaluate)
    data_files.append(('share/' + package_name + '/tanks/matrix', matrix_files))
# The nodes' parameters files (--params-file format) and the RViz view, share/aifi_sim/config.
data_files.append(('share/' + package_name + '/config',
                   sorted(glob(os.path.join(package_name, 'config', '*.yaml'))
                          + glob(os.path.join(package_name, 'config', '*.rviz')))))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Explicit root: editable installs then put this folder on sys.path
    # through a plain .pth entry, so the package wins over the same-named
    # (namespace) folder at the repository root when that is the cwd.
    package_dir={'': '.'},
    package_data={package_name: ['tanks/*.yaml', 'tanks/matrix/*.yaml', 'config/*.yaml',
                                 'config/*.rviz']},
    data_files=data_files,
    install_requires=['setuptools', 'numpy', 'pymunk', 'PyYAML'],
    zip_safe=True,
    author='Aifi developers',
    author_email='aifi-dev@essex-robotics.example.org',
    maintainer='Aifi developers',
    maintainer_email='aifi-dev@essex-robotics.example.org',
    keywords=['ROS'],
    classifiers=[
        'Intended Audience :: Developers',
        'Programming Language :: Python',
        'Topic :: Software Development',
    ],
    description=(
        'Simulated Aifi robotic fish and tank: pymunk level-plane dynamics with a '
        'hydrodynamic stand-in, a vertical depth model, noisy sensors, and '
        'sim_node, the sensor/servo driver that owns simulated time.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim_node = aifi_sim.sim_node:main',
            'tail_beat = aifi_sim.tail_beat_node:main',
        ],
    },
)
