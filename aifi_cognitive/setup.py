from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'aifi_cognitive'

data_files = [
    ('share/ament_index/resource_index/packages',
        ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
    # The node's parameters file (--params-file format).
    ('share/' + package_name + '/config',
        sorted(glob(os.path.join(package_name, 'config', '*.yaml')))),
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Explicit root: editable installs then put this folder on sys.path
    # through a plain .pth entry, so the package wins over the same-named
    # (namespace) folder at the repository root when that is the cwd.
    package_dir={'': '.'},
    package_data={package_name: ['data/*.json', 'config/*.yaml']},
    data_files=data_files,
    install_requires=['setuptools'],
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
        'Cognitive layer of the Aifi controller: event extraction, level/vertical '
        'MDP states, Q-learning, and planner_node.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'planner_node = aifi_cognitive.planner_node:main',
        ],
    },
)
