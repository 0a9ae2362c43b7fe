"""
latent_control: GPLVM latent spaces learnt from demonstrations, and control in them.

The library modules (models, DMPs, TD(0), robots, data sets) never import rclpy; the
ROS 2 node adapters live in :mod:`latent_control.nodes`.
"""

__version__ = '0.1.0'
