from setuptools import find_packages, setup

package_name = 'aifi_msgs_py'

data_files = [
    ('share/ament_index/resource_index/packages',
        ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Explicit root: editable installs then put this folder on sys.path
    # through a plain .pth entry, so the package wins over the same-named
    # (namespace) folder at the repository root when that is the cwd.
    package_dir={'': '.'},
    data_files=data_files,
    package_data={package_name: ['fastdds_profiles.xml']},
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
        'Interfaces of the Aifi robotic-fish node graph: topic and service names, '
        'QoS profiles, enums of swim patterns / behaviours / actions, and '
        'converters between the project dataclasses and standard ROS 2 messages '
        '(no custom .msg packages).'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
)
