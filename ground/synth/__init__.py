"""Synthetic panoramic scenes: fisheye views of people around the pad, with their labels."""
