from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'aifi_swim_patterns'

data_files = [
    ('share/ament_index/resource_index/packages',
        ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]

# Parameter files live inside the python package (aifi_swim_patterns/config/*.yaml)
# so that editable installs find them through package_data; they are also
# installed to share/aifi_swim_patterns/config for ROS-style lookups.
config_files = sorted(glob(os.path.join(package_name, 'config', '*.yaml')))
if config_files:
    data_files.append(('share/' + package_name + '/config', config_files))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Explicit root: editable installs then put this folder on sys.path
    # through a plain .pth entry, so the package wins over the same-named
    # (namespace) folder at the repository root when that is the cwd.
    package_dir={'': '.'},
    package_data={package_name: ['config/*.yaml']},
    data_files=data_files,
    install_requires=['setuptools', 'PyYAML'],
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
        'Swim-pattern layer of the Aifi controller: kinematic functions of the '
        'tail joints for each swim pattern, and swim_pattern_node.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'swim_pattern_node = aifi_swim_patterns.swim_pattern_node:main',
        ],
    },
)
