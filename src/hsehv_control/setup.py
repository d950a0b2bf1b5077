from glob import glob

from setuptools import find_packages, setup

package_name = 'hsehv_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='hsehv maintainers',
    maintainer_email='maintainers@hsehv.org',
    description='Active guide control of a high-speed elevator car: controllers, evaluation and tuning.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'guide_controller = hsehv_control.nodes.guide_controller:main',
        ],
    },
)
