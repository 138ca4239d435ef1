"""Build script for the mrfob_sim ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'mrfob_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    # The arm's MJCF, loaded beside its module (mrfob_sim.core.arm.model).
    package_data={'mrfob_sim.core.arm': ['sea_arm.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='mrfob developers',
    maintainer_email='mrfob-dev@example.org',
    description='Simulated series-elastic actuator and virtual environment actuator.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'actuator = mrfob_sim.entry:actuator',
            'environment = mrfob_sim.entry:environment',
            'arm = mrfob_sim.entry:arm',
            'outer_loop = mrfob_sim.entry:outer_loop',
        ],
    },
)
